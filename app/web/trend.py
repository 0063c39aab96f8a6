"""The fleet page's trend of latest verdicts, one letter per flight: built in Python because the page
draws eight per airframe, and a Jinja macro per letter was a third of the page's time at 200 airframes."""

from __future__ import annotations

from collections.abc import Sequence

from markupsafe import Markup

_KNOWN = ("healthy", "suspect", "fault", "unknown")
# the words are the group's label for screen readers; the letters only show them
_LETTER = {v: Markup(f'<span class="mini verdict-{v}" data-verdict="{v}" title="{v}">{v[0].upper()}</span>')
           for v in _KNOWN}


def trend_markup(verdicts: Sequence[str]) -> Markup:
    """One coloured letter per verdict, oldest first, labelled in words for screen readers."""
    shown = [v if v in _LETTER else "unknown" for v in verdicts]
    label = "latest verdicts, oldest first: " + (", ".join(shown) if shown else "none")
    return Markup('<span class="trend" role="img" aria-label="{}">{}</span>').format(
        label, Markup("").join(_LETTER[v] for v in shown))
