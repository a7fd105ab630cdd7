"""The GitHub Classroom recipe of docs/ci.md, run the way Classroom runs it: the autograding tests
of the documented workflow, each its setup command and then its command, through Node's
`@actions/exec` (the command line split into a program and its arguments, no shell, with the
bare environment Classroom's action gives), one job's tests in one shared student repository.

The grader is cloned, by the documented command, from a commit of this working tree instead of
GitHub (in a fresh clone of the project, the working tree is the committed content). That commit
carries a stand-in `.venv` whose `bin/grader` is this project's own (installed editable, so it
runs this working tree's code) and whose stamp tells scripts/setup.sh the package is installed:
setup.sh runs for real (its package checks, its stamp check) but installs nothing, which keeps
the test quick and off PyPI. What is not covered is pip making a fresh .venv; `scripts/test`
runs setup.sh for that."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs" / "ci.md"
GRADER_URL = "https://github.com/COURSE/glsl-lighting-grader"
NODE_DIR = ROOT / ".cache" / "classroom-node"
"""Where `@actions/exec` is installed from npm, once (.cache/ is ignored by git)."""
BIN = Path(sys.executable).parent
"""This project's virtual environment: the stand-in .venv's programs are its."""

RUNNER = """\
// Runs each job's tests as Classroom does: per test, its setup command, then its command.
import * as exec from '@actions/exec';
import { spawnSync } from 'node:child_process';
import { readFileSync, writeFileSync } from 'node:fs';

const [planFile, outFile] = process.argv.slice(2);
// The environment Classroom's command grader gives a test, nothing of this one's.
const env = { PATH: process.env.PATH, HOME: process.env.HOME, FORCE_COLOR: 'true' };
const results = [];
for (const job of JSON.parse(readFileSync(planFile, 'utf8'))) {
  for (const test of job.tests) {
    for (const [step, command] of [['setup', test.setup], ['command', test.command]]) {
      let stdout = '';
      let stderr = '';
      let code;
      if (job.shell) {
        // The same command line through /bin/sh, as an action that runs it in a shell would.
        const run = spawnSync(command, { cwd: job.cwd, env, shell: true, encoding: 'utf8' });
        [code, stdout, stderr] = [run.status, run.stdout, run.stderr];
      } else {
        code = await exec.exec(command, [], {
          cwd: job.cwd, env, ignoreReturnCode: true, silent: true,
          listeners: { stdout: (d) => { stdout += d; }, stderr: (d) => { stderr += d; } },
        });
      }
      results.push({ job: job.name, test: test.name, step, command, code, stdout, stderr });
    }
  }
}
writeFileSync(outFile, JSON.stringify(results, null, 1));
"""


def _yaml_scalar(text: str) -> str:
    """The value of a one-line YAML scalar, as the documented workflow writes them."""
    text = text.strip()
    if text.startswith("'"):
        assert text.endswith("'"), text
        return text[1:-1].replace("''", "'")
    if text.startswith('"'):
        return json.loads(text)
    return text


def documented_tests() -> list[dict[str, str]]:
    """The autograding tests of docs/ci.md's Classroom workflow, in order."""
    section = DOCS.read_text(encoding="utf-8").split("## GitHub Classroom", 1)[1]
    workflow = section.split("```yaml\n", 1)[1].split("```", 1)[0]
    tests: list[dict[str, str]] = []
    for step in workflow.split("\n      - name: ")[1:]:
        if "autograding-command-grader" not in step:
            continue
        fields = dict(re.findall(r"^ {10}([\w-]+): (.+)$", step, re.MULTILINE))
        tests.append(
            {
                "name": _yaml_scalar(fields["test-name"]),
                "setup": _yaml_scalar(fields["setup-command"]),
                "command": _yaml_scalar(fields["command"]),
                "timeout": _yaml_scalar(fields["timeout"]),
                "max-score": _yaml_scalar(fields["max-score"]),
            }
        )
    return tests


def _outside_quotes(command: str) -> str:
    """The command line less its double-quoted parts, the grouping @actions/exec honours."""
    return re.sub(r'"[^"]*"', " ", command)


def _run(args: list[str], **kwargs: Any) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, check=True, capture_output=True, text=True, timeout=120, **kwargs)


def actions_exec() -> tuple[str, Path]:
    """Node, and the runner in a folder whose node_modules holds @actions/exec, installed from
    npm the first time."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.fail("Node.js and npm run Classroom's @actions/exec here: apt-get install nodejs npm")
    if not (NODE_DIR / "node_modules" / "@actions" / "exec" / "package.json").is_file():
        NODE_DIR.mkdir(parents=True, exist_ok=True)
        try:
            _run(
                [npm, "install", "--no-save", "--no-audit", "--no-fund", "--loglevel=error"]
                + ["--prefix", str(NODE_DIR), "@actions/exec"]
            )
        except subprocess.CalledProcessError as exc:
            pytest.fail(f"npm could not install @actions/exec: {exc.stderr}")
    runner = NODE_DIR / "classroom.mjs"
    runner.write_text(RUNNER, encoding="utf-8")
    return node, runner


def grader_repository(folder: Path) -> str:
    """A bare repository with one commit, of this working tree (what git does not ignore) plus
    the stand-in .venv, on branch main and as tag v1; its file:// URL."""
    git = ["git", f"--git-dir={folder}"]
    env = {
        **os.environ,
        "GIT_AUTHOR_NAME": "test",
        "GIT_AUTHOR_EMAIL": "test@example.invalid",
        "GIT_COMMITTER_NAME": "test",
        "GIT_COMMITTER_EMAIL": "test@example.invalid",
    }
    _run(["git", "init", "--quiet", "--bare", str(folder)])
    _run([*git, f"--work-tree={ROOT}", "add", "--all"], env=env)

    def add(mode: str, data: str, path: str) -> None:
        blob = _run([*git, "hash-object", "-w", "--stdin"], input=data).stdout.strip()
        _run([*git, "update-index", "--add", "--cacheinfo", f"{mode},{blob},{path}"])

    if not (BIN / "grader").is_file():
        pytest.fail(f"no {BIN / 'grader'}: run the tests with the project's .venv (bash scripts/setup.sh)")
    stamp = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    add("120000", str(BIN / "python"), ".venv/bin/python")
    add("120000", str(BIN / "grader"), ".venv/bin/grader")
    add("100644", f"{stamp} runtime\n", ".venv/.grader-installed")
    tree = _run([*git, "write-tree"]).stdout.strip()
    commit = _run([*git, "commit-tree", tree, "-m", "the working tree"], env=env).stdout.strip()
    _run([*git, "update-ref", "refs/heads/main", commit])
    _run([*git, "symbolic-ref", "HEAD", "refs/heads/main"])
    _run([*git, "tag", "v1", commit])
    return f"file://{folder}"


def student(folder: Path, files: dict[str, Path]) -> Path:
    """A student's repository (without .git: grading does not look at it) holding `files`."""
    for name, source in files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, folder / name)
    return folder


@pytest.fixture(scope="module")
def classroom(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Three jobs of the documented tests, run by Node: a correct shader on every test, a wrong
    one on exercise 2's test (with the grader pinned to a tag), and the first test again under a
    shell. Returns the tests, the results of each step and the seconds it all took."""
    started = time.monotonic()
    tmp = tmp_path_factory.mktemp("classroom")
    node, runner = actions_exec()
    url = grader_repository(tmp / "grader.git")
    tests = documented_tests()
    assert len(tests) >= 2, "docs/ci.md's Classroom workflow has one autograding test per exercise"
    for test in tests:
        assert GRADER_URL in test["setup"], test["setup"]
    local = [{**t, "setup": t["setup"].replace(GRADER_URL, url)} for t in tests]
    (exercise_2,) = (t for t in local if t["name"] == "Exercise 2")
    pinned = {**exercise_2, "setup": exercise_2["setup"].replace("--branch main", "--branch v1")}
    assert pinned["setup"] != exercise_2["setup"], "the documented clone names its branch: --branch main"
    correct = {
        "shaders/basicLlumShader.vert": ROOT / "scenes" / "corpus" / "correct" / "ex6_final.vert",
        "widget.json": ROOT / "examples" / "final" / "widget.json",
    }
    jobs = [
        {"name": "correct", "cwd": str(student(tmp / "correct", correct)), "tests": local},
        {
            "name": "wrong",
            "cwd": str(student(tmp / "wrong", {"ex2.vert": ROOT / "examples" / "broken" / "ex2.vert"})),
            "tests": [pinned],
        },
        {"name": "shell", "cwd": str(student(tmp / "shell", correct)), "tests": local[:1], "shell": True},
    ]
    plan, out = tmp / "plan.json", tmp / "results.json"
    plan.write_text(json.dumps(jobs), encoding="utf-8")
    subprocess.run([node, str(runner), str(plan), str(out)], check=True, timeout=300)
    results = json.loads(out.read_text(encoding="utf-8"))
    return {"tests": tests, "results": results, "seconds": time.monotonic() - started}


def steps(classroom: dict[str, Any], job: str, step: str) -> list[dict[str, Any]]:
    return [r for r in classroom["results"] if r["job"] == job and r["step"] == step]


def show(result: dict[str, Any]) -> str:
    return f"{result['test']} {result['step']}: {result['command']}\n{result['stdout']}{result['stderr']}"


def test_the_documented_commands_need_no_shell() -> None:
    tests = documented_tests()
    assert [t["name"] for t in tests] == [f"Exercise {n}" for n in range(1, 7)]
    for n, test in enumerate(tests, 1):
        assert test["command"] == f"bash .grader/scripts/classroom.sh grade {n}"
        assert test["setup"] == tests[0]["setup"], "every test has the same setup command"
        for command in (test["setup"], test["command"]):
            # Outside the one double-quoted argument of `bash -c`: a program and plain words.
            assert not re.search(r"[&|;<>$`'\\]", _outside_quotes(command)), command
            assert command.count('"') in (0, 2), command
    assert tests[0]["setup"].startswith('bash -c "') and tests[0]["setup"].endswith('"')
    inner = tests[0]["setup"][len('bash -c "') : -1]
    assert not re.search(r"[$`'\\]", inner), "the quoted script is the same argument to a shell"
    # The commands a teacher enters, in the list above the workflow, are the workflow's.
    section = DOCS.read_text(encoding="utf-8").split("## GitHub Classroom", 1)[1]
    assert f"  ```\n  {tests[0]['setup']}\n  ```" in section
    assert f"  ```\n  {tests[0]['command']}\n  ```" in section


@pytest.mark.slow
def test_a_correct_shader_passes_every_test_and_the_setup_runs_once(classroom: dict[str, Any]) -> None:
    setups = steps(classroom, "correct", "setup")
    commands = steps(classroom, "correct", "command")
    assert len(setups) == len(commands) == len(classroom["tests"])
    for result in setups + commands:
        assert result["code"] == 0, show(result)
        assert result["stderr"] == "", show(result)
    assert "classroom: set up the grader (commit " in setups[0]["stdout"], show(setups[0])
    for result in setups[1:]:
        # The job's later tests find the clone and the set-up done: no second clone (git's
        # exit 128), no second set-up.
        assert result["stdout"].startswith("classroom: the grader is set up (commit "), show(result)
        assert "setup:" not in result["stdout"], show(result)
    for n, result in enumerate(commands, 1):
        assert f"Exercise {n}: " in result["stdout"], show(result)
        assert re.search(r"^Total: (\S+) / \1 points", result["stdout"], re.MULTILINE), show(result)


@pytest.mark.slow
def test_a_wrong_shader_fails_its_test_with_the_report_on_stdout(classroom: dict[str, Any]) -> None:
    (setup,) = steps(classroom, "wrong", "setup")
    (result,) = steps(classroom, "wrong", "command")
    assert "--branch v1" in setup["command"]
    assert setup["code"] == 0 and setup["stderr"] == "", show(setup)
    assert result["code"] == 1, show(result)
    assert result["stderr"] == "", "Classroom may fail a test on standard error: the report is on stdout"
    assert "Exercise 2: " in result["stdout"], show(result)
    assert "ex2.vert: " in result["stdout"], show(result)
    assert re.search(r"^grader: \S+ / 10 points is below --min-score 100%$", result["stdout"], re.MULTILINE)


@pytest.mark.slow
def test_the_same_commands_work_under_a_shell(classroom: dict[str, Any]) -> None:
    for result in steps(classroom, "shell", "setup") + steps(classroom, "shell", "command"):
        assert result["code"] == 0 and result["stderr"] == "", show(result)
    (result,) = steps(classroom, "shell", "command")
    assert "Exercise 1: " in result["stdout"], show(result)


@pytest.mark.slow
def test_the_recipe_is_quick(classroom: dict[str, Any]) -> None:
    assert classroom["seconds"] < 60
