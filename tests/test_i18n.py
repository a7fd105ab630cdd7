"""Feedback in the course's languages: the catalogues are complete and current, translations keep
their placeholders, every output says a grading in Catalan or Spanish with the same ids, and the
command line, Gradescope's bundle and the service pick the language as documented."""

from __future__ import annotations

import copy
import json
import pickle
import re
import string
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from babel.messages.extract import extract_from_dir
from babel.messages.frontend import parse_mapping_cfg
from babel.messages.pofile import read_po

from conftest import REFERENCES, ROOT
from grader import HandIn, LocalRunner, grade_submission
from grader.i18n import LANGUAGES, Joined, Message, Point, Translator, pick_language, translator
from grader.report.formats import render, to_gradescope, to_junit, to_prairielearn
from grader.report.localize import localized
from grader.report.records import SubmissionReport
from grader.report.text import submission_text

LOCALE = ROOT / "grader" / "locale"
TRANSLATED = [lang for lang in LANGUAGES if lang != "en"]
KEYWORDS = {"_": None, "gettext": None, "N_": None, "Message": None, "say": None}
"""As scripts/translations extracts them."""


def _catalogue(path: Path):
    with path.open("rb") as f:
        return read_po(f)


def _messages(path: Path) -> dict[str, object]:
    return {m.id: m for m in _catalogue(path) if m.id}


def _fields(text: str) -> list[tuple[str, str, str]]:
    """A message's placeholders: {name:spec!conversion} of str.format, and %-style ones."""
    found = [
        (name, spec or "", conversion or "")
        for _, name, spec, conversion in string.Formatter().parse(text)
        if name is not None
    ]
    return sorted(found) + sorted(("%", m, "") for m in re.findall(r"%(?:\(\w+\))?[sdfr]", text))


@pytest.mark.parametrize("lang", TRANSLATED)
def test_every_message_has_a_translation(lang):
    template = _messages(LOCALE / "grader.pot")
    catalogue = _messages(LOCALE / lang / "LC_MESSAGES" / "grader.po")
    assert sorted(catalogue) == sorted(template), "run scripts/translations update"
    untranslated = [m.id for m in catalogue.values() if not m.string or m.fuzzy]
    assert not untranslated, f"{lang}: {len(untranslated)} untranslated or fuzzy, e.g. {untranslated[0]!r}"


@pytest.mark.parametrize("lang", TRANSLATED)
def test_translations_keep_the_placeholders(lang):
    dropped = [
        (m.id, m.string)
        for m in _messages(LOCALE / lang / "LC_MESSAGES" / "grader.po").values()
        if _fields(m.id) != _fields(m.string)
    ]
    assert not dropped, f"{lang}: placeholders differ in {dropped[0]}"


def test_a_dropped_placeholder_is_caught():
    assert _fields("expected {expected}, got {got:.3f}") != _fields("s'esperava {expected}")
    assert _fields("at {position}") == _fields("a la posició {position}")


@pytest.mark.slow
def test_the_template_holds_every_message_of_the_code_templates_and_exercises():
    with (ROOT / "babel.cfg").open() as cfg:
        method_map, options_map = parse_mapping_cfg(cfg)
    found = {message for _, _, message, *_ in extract_from_dir(str(ROOT), method_map, options_map, KEYWORDS)}
    found = {m if isinstance(m, str) else m[0] for m in found}
    template = set(_messages(LOCALE / "grader.pot"))
    assert found - template == set(), "run scripts/translations extract and update"
    assert template - found == set(), "the template has messages the code no longer has"
    # The exercises' titles and messages are among them.
    assert "Blue plastic floor and wall" in template and "The key moves are wrong." in template


def test_a_message_remembers_its_id_through_pickle_and_deepcopy():
    message = Message("The light is at {value} in SCA", value=Point((1.0, 0.004, -1.5)))
    assert message == "The light is at (1.00, 0.00, -1.50) in SCA"
    for copied in (pickle.loads(pickle.dumps(message)), copy.deepcopy(message)):
        assert copied == message and copied.msgid == message.msgid
    joined = pickle.loads(pickle.dumps(Joined(" ", [message, "Passed."])))
    assert joined.parts[0].msgid == message.msgid
    ca = translator("ca").text(message)
    assert ca == "El focus de llum és a (1,00; 0,00; -1,50) en SCA"


def test_numbers_in_prose_are_written_as_the_language_writes_them():
    assert [translator(lang).points(2.5) for lang in LANGUAGES] == ["2.5", "2,5", "2,5"]
    assert translator("ca").number(21000000, ",") == "21.000.000"
    assert translator("en").number(21000000, ",") == "21,000,000"
    # GLSL stays GLSL: a parameter given as text is not a number to localize.
    assert translator("es").say("pow(..., {value}): the exponent is fixed, not matshin", value="8.5") == (
        "pow(..., 8.5): el exponente es fijo, no matshin"
    )


def test_an_unknown_language_is_refused():
    with pytest.raises(ValueError, match="unknown language 'fr'"):
        Translator("fr")


def test_accept_language_picks_the_preferred_known_language():
    assert pick_language("ca-ES,ca;q=0.9,es;q=0.8,en;q=0.5") == "ca"
    assert pick_language("fr-FR,es;q=0.7,en;q=0.9") == "en"
    assert pick_language("fr-FR, es;q=0.7") == "es"
    assert pick_language("", "es") == "es" and pick_language(None) == "en"


def test_a_missing_mo_is_compiled_from_the_po(tmp_path, monkeypatch):
    import grader.i18n as i18n

    folder = tmp_path / "ca" / "LC_MESSAGES"
    folder.mkdir(parents=True)
    (folder / "grader.po").write_bytes((LOCALE / "ca" / "LC_MESSAGES" / "grader.po").read_bytes())
    monkeypatch.setattr(i18n, "LOCALE_DIR", tmp_path)
    assert Translator("ca").gettext("Passed.") == "Correcte."
    assert not (folder / "grader.mo").exists()


@pytest.fixture(scope="module")
def graded(grader) -> SubmissionReport:
    """A Phong shader whose light moves with the camera, with its pictures: a mistake, a fit."""
    shader = ROOT / "examples" / "broken" / "ex2.vert"
    handed_in = HandIn.shader(shader.read_bytes(), shader.name)
    return grade_submission(handed_in, LocalRunner(grader), images=True)


@pytest.fixture(scope="module")
def failing(grader) -> SubmissionReport:
    """Lambert where Phong is asked, without widget values: judged checks and a finding too."""
    shader = REFERENCES / "ex1.vert"
    return grade_submission(
        HandIn.shader(shader.read_bytes(), "ex1.vert"), LocalRunner(grader), exercises=[2, 3]
    )


def test_english_is_the_report_as_it_was(graded):
    assert submission_text(graded) == submission_text(graded, lang="en")
    assert localized(graded, translator("en")) is graded


def test_the_text_report_in_catalan_and_spanish(graded, failing):
    ca = submission_text(graded, lang="ca")
    assert "9 / 10 punts" in ca and "Exercici 2: Phong: afegeix el terme especular" in ca
    assert "0,5 / 0,5" in ca
    assert (
        "Error: El focus de llum es mou amb la càmera: posFocus no es multiplica per view. Costa 1 punt" in ca
    )
    assert "Fes servir (view * vec4(posFocus, 1.0)).xyz." in ca  # GLSL as GLSL
    es = submission_text(failing, lang="es")
    assert "Ejercicio 3: Suelo y pared de plástico azul" in es
    assert "No se ha dado ningún material del suelo y la pared" in es
    assert "Por ejemplo, el vértice" in es and "se esperaba (" in es
    for english in ("points", "Exercise ", "Mistake:", "The floor/wall", "For example"):
        assert english not in es


@pytest.mark.parametrize("lang", TRANSLATED)
def test_no_english_is_left_in_a_translated_report(failing, graded, lang):
    english = submission_text(failing) + submission_text(graded)
    said = submission_text(failing, lang=lang) + submission_text(graded, lang=lang)
    sentences = {s for s in re.split(r"(?<=[.:])\s+|\n", english) if len(s) > 30 and " the " in s}
    left = [s for s in sentences if s in said]
    assert not left, f"left in English: {left[:3]}"


TEXT = ("title", "message", "explanation", "summary", "light_position_space", "uniforms", "problems")


def _ids(data):
    """What stays the same in every language: names, ids, statuses, numbers (and which uniforms)."""
    if isinstance(data, dict):
        kept = {k: _ids(v) for k, v in data.items() if k not in TEXT}
        return kept | ({"uniforms": sorted(data["uniforms"])} if "uniforms" in data else {})
    if isinstance(data, list):
        return [_ids(v) for v in data]
    return data


def test_the_json_keeps_its_ids_in_every_language(graded, failing):
    for result in (graded, failing):
        answers = {lang: json.loads(render(result, "json", lang)) for lang in LANGUAGES}
        assert answers["en"] == json.loads(result.to_json())
        assert _ids(answers["ca"]) == _ids(answers["en"]) == _ids(answers["es"])
        assert answers["ca"]["exercises"][0]["title"] != answers["en"]["exercises"][0]["title"]
    mistake = json.loads(render(graded, "json", "es"))["exercises"][0]["mistake"]
    assert mistake["id"] == "light_not_in_sco" and mistake["title"].startswith("El foco de luz se mueve")


def test_gradescope_prairielearn_and_junit_in_catalan(graded):
    gradescope = to_gradescope(graded, lang="ca")
    assert gradescope["tests"][0]["name"].startswith("Exercici 2: ")
    assert gradescope["output"] == submission_text(graded, lang="ca")
    assert [t["tags"] for t in gradescope["tests"]] == [t["tags"] for t in to_gradescope(graded)["tests"]]
    failed = [t for t in gradescope["tests"] if t["status"] == "failed"]
    assert failed and "posFocus es dona en SCA" in failed[0]["output"]
    assert any(t["output"] == "Correcte." for t in gradescope["tests"])
    prairielearn = to_prairielearn(graded, lang="ca")
    assert prairielearn["message"].startswith("9 / 10 punts")
    assert {i["label"] for i in prairielearn["images"]} >= {
        "Exercici 2: el teu render",
        "Exercici 2: referència",
    }
    assert 'name="ex2.vert: Exercici 2: Phong: afegeix el terme especular"' in to_junit(graded, lang="ca")


GRADER = [sys.executable, "-m", "grader.cli"]


def _run(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    import os

    environ = {k: v for k, v in os.environ.items() if k != "GRADER_LANG"} | (env or {})
    return subprocess.run(
        [*GRADER, *args], capture_output=True, text=True, timeout=120, cwd=ROOT, env=environ
    )


def test_grade_lang_and_grader_lang(tmp_path):
    shader = str(ROOT / "examples" / "broken" / "ex2.vert")
    catalan = _run("grade", shader, "--lang", "ca")
    assert catalan.returncode == 0, catalan.stderr
    assert catalan.stdout.startswith("ex2.vert: 9 / 10 punts")
    spanish = _run("grade", shader, "--format", "gradescope", env={"GRADER_LANG": "es"})
    assert spanish.returncode == 0 and json.loads(spanish.stdout)["tests"][0]["name"].startswith(
        "Ejercicio 2"
    )
    english = _run("grade", shader, "--lang", "en", env={"GRADER_LANG": "es"})  # the option wins
    assert english.stdout.startswith("ex2.vert: 9 / 10 points")


def test_a_bad_language_is_a_one_line_usage_error():
    shader = str(ROOT / "examples" / "broken" / "ex2.vert")
    option = _run("grade", shader, "--lang", "fr")
    assert option.returncode == 2 and option.stderr.strip() == "grader: --lang must be en, ca or es, got 'fr'"
    variable = _run("grade", shader, env={"GRADER_LANG": "de"})
    assert variable.returncode == 2
    assert variable.stderr.strip() == "grader: GRADER_LANG must be en, ca or es, got 'de'"


def test_an_invalid_submission_is_said_in_the_language(tmp_path):
    empty = tmp_path / "ex1.vert"
    empty.write_text("")
    result = _run("grade", str(empty), "--lang", "es", "--format", "prairielearn")
    assert result.returncode == 0 and json.loads(result.stdout)["message"] == "ex1.vert está vacío"


def test_the_gradescope_bundle_carries_the_language(tmp_path):
    from grader.errors import UsageError
    from grader.platforms.gradescope import build_gradescope_bundle

    names = build_gradescope_bundle(tmp_path / "b.zip", lang="ca")
    with zipfile.ZipFile(tmp_path / "b.zip") as archive:
        assert 'export GRADER_LANG="${GRADER_LANG:-ca}"' in archive.read("run_autograder").decode()
    assert "grader/locale/ca/LC_MESSAGES/grader.po" in names
    with pytest.raises(UsageError, match="--lang must be"):
        build_gradescope_bundle(tmp_path / "c.zip", lang="fr")


def test_the_class_results_in_spanish(grader, tmp_path):
    from grader.batch import ClassPages, discover_class, grade_class
    from grader.report.classes import results_csv, results_json

    students = discover_class(ROOT / "examples", grader.settings)
    pages = ClassPages(tmp_path / "class.html", ROOT / "examples", students, grader.settings, lang="es")
    rows = grade_class(students, LocalRunner(grader), pages=pages)
    pages.finish(rows)
    page = (tmp_path / "class.html").read_text()
    assert '<html lang="es">' in page and "Errores habituales" in page and "Informe del grupo" in page
    student = next((tmp_path / "class-students").glob("*.html")).read_text()
    assert "Ejercicio " in student and "Comprobación" in student
    english, spanish = json.loads(results_json(rows)), json.loads(results_json(rows, lang="es"))
    assert _ids(english) == _ids(spanish) and english != spanish
    assert results_csv(rows, [1, 2]).splitlines()[0] == results_csv(rows, [1, 2], lang="es").splitlines()[0]


@pytest.fixture(scope="module")
def service(grader, tmp_path_factory):
    from fastapi.testclient import TestClient

    from grader.service import ServiceSettings, create_app

    settings = ServiceSettings(data_dir=tmp_path_factory.mktemp("service"), workers=1)
    with TestClient(create_app(settings, pool=LocalRunner(grader))) as client:
        yield client


def _upload(name: str, data: bytes) -> dict[str, tuple[str, bytes, str]]:
    return {"shader": (name, data, "application/octet-stream")}


def test_the_upload_page_speaks_the_browsers_language(service):
    page = service.get("/", headers={"Accept-Language": "es-ES,es;q=0.9,en;q=0.5"})
    assert '<html lang="es">' in page.text and "Corrige el shader de la práctica de iluminación" in page.text
    assert "Suelo y pared de plástico azul" in page.text and "lang" not in page.cookies
    assert '<html lang="en">' in service.get("/", headers={"Accept-Language": "fr"}).text
    shader = (ROOT / "examples" / "broken" / "ex2.vert").read_bytes()
    result = service.post("/", files=_upload("ex2.vert", shader), headers={"Accept-Language": "ca"})
    assert result.status_code == 200
    assert "Exercici 2: Phong: afegeix el terme especular" in result.text and "Costa 1 punt" in result.text
    missing = service.post("/", files=_upload("", b""), headers={"Accept-Language": "ca"})
    assert "tria un fitxer .vert o enganxa el text del shader" in missing.text


def test_the_language_switch_is_a_link_that_is_remembered(service):
    page = service.get("/", headers={"Accept-Language": "es"})
    assert 'href="/?lang=ca"' in page.text and "<script>" not in page.text  # a plain link: the CSP
    switched = service.get("/?lang=ca", headers={"Accept-Language": "es"})
    assert '<html lang="ca">' in switched.text and switched.cookies.get("lang") == "ca"
    assert "lang=ca" in switched.headers["set-cookie"] and "SameSite=lax" in switched.headers["set-cookie"]
    later = service.get("/", headers={"Accept-Language": "es"})  # the client keeps the cookie
    assert '<html lang="ca">' in later.text
    service.cookies.clear()


def test_the_api_answers_in_the_accepted_language_with_the_same_ids(service):
    shader = (ROOT / "examples" / "broken" / "ex2.vert").read_bytes()
    english = service.post("/grade", files=_upload("ex2.vert", shader), data={"images": "false"}).json()
    spanish = service.post(
        "/grade",
        files=_upload("ex2.vert", shader),
        data={"images": "false"},
        headers={"Accept-Language": "es"},
    ).json()
    english.pop("timing"), spanish.pop("timing")
    assert _ids(english) == _ids(spanish)
    assert spanish["exercises"][0]["title"] == "Phong: añade el término especular"
    assert english["exercises"][0]["title"] == "Phong: add the specular term"


@pytest.mark.parametrize("lang", TRANSLATED)
def test_a_report_read_back_from_json_is_said_as_the_grading_itself(graded, failing, lang):
    """A stored report (a class job's rows) holds plain strings, not Messages: its text is matched
    to the catalogue's templates and said the same."""
    tr = translator(lang)
    for result in (graded, failing):
        said = json.loads(json.dumps(localized(result, tr).to_dict(timing=False)))
        assert localized(json.loads(result.to_json(timing=False)), tr) == said


def test_text_that_is_no_message_stays_as_it_is():
    tr = translator("ca")
    compiler = "0:38(1): error: syntax error, unexpected IF, expecting ',' or ';'"
    assert tr.text(compiler) == compiler
    assert tr.text("Error: Something big here") == "Error: Something big here"
    assert tr.text("ok") == "ok" and tr.text("") == ""
