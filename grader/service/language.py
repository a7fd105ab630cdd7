"""The upload page's language: the one a link of the page's switch chose (`?lang=ca`, then
remembered in the `lang` cookie), else the browser's Accept-Language, else GRADER_LANG."""

from __future__ import annotations

from fastapi import Request, Response

from grader.i18n import LANGUAGES, pick_language

COOKIE = "lang"
COOKIE_MAX_AGE_S = 365 * 24 * 3600
NAMES = {"ca": "Català", "es": "Español", "en": "English"}
"""Each language in its own words, as the switch shows it."""


def chosen_language(request: Request) -> str | None:
    """The language the page's switch asks for (`?lang=`), if it is one of LANGUAGES."""
    lang = request.query_params.get("lang")
    return lang if lang in LANGUAGES else None


def page_language(request: Request, default: str) -> str:
    """The language a page is shown in for this request."""
    remembered = request.cookies.get(COOKIE)
    if remembered in LANGUAGES:
        return chosen_language(request) or str(remembered)
    return chosen_language(request) or pick_language(request.headers.get("accept-language"), default)


def remember(response: Response, lang: str) -> None:
    """Keeps the switch's choice for the next pages (a plain cookie: the page runs no script)."""
    response.set_cookie(COOKIE, lang, max_age=COOKIE_MAX_AGE_S, path="/", samesite="lax", httponly=True)
