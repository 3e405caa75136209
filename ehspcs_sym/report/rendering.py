"""What keeps drawing a report figure cheap, without changing what it shows.

Measured on the report's eleven figures (profiles in benchmarks/README.md),
most of matplotlib's time went to work that does not change the picture:

- **Titles placed by search.**  An axes title left to matplotlib is moved
  above the y axis' offset text ("1e6") when the two overlap; finding out
  lays out every tick label of the axis once more for every title.
  :func:`set_title` pins the title at the top of its axes, where the search
  leaves it whenever nothing overlaps, and :func:`png` checks afterwards,
  from the extents the drawing already computed, whether an offset text does
  overlap a title; only then is the title moved as matplotlib moves it, and
  the figure drawn again.
- **Log tick labels in mathtext.**  ``10^{-3}`` as mathtext is parsed by
  pyparsing, a few milliseconds a label (a third of a second for the Bode and
  pole-zero figure).  :func:`plain_log_labels` writes the same labels in
  plain text with Unicode superscripts (``10⁻³``, ``2×10⁻¹``, ``−10⁵``);
  a label outside that small grammar is left in mathtext.
"""

from __future__ import annotations

import functools
import re

SUPERSCRIPTS = str.maketrans("0123456789-+", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻⁺")
MINUS = "\N{MINUS SIGN}"  # what mathtext draws for '-', and matplotlib's tick labels use (axes.unicode_minus)

_MATHDEFAULT = re.compile(r"\$\\mathdefault\{(.*)\}\$")
_POWER = re.compile(r"(-?)(?:([0-9.]+)\\times)?([0-9.]+)\^\{(-?[0-9]+)\}")
_NUMBER = re.compile(r"-?[0-9.]+(?:e[-+]?[0-9]+)?")


def plain_label(label: str) -> str:
    """A log axis' mathtext tick label (what ``LogFormatterSciNotation`` writes) in plain text.

    ``$\\mathdefault{10^{-3}}$`` -> ``10⁻³``, ``$\\mathdefault{-2\\times10^{5}}$``
    -> ``−2×10⁵``, ``$\\mathdefault{0.5}$`` -> ``0.5``; an empty label stays
    empty, and any other label is returned as it is (still mathtext).
    """
    whole = _MATHDEFAULT.fullmatch(label)
    if whole is None:
        return label
    inner = whole.group(1)
    power = _POWER.fullmatch(inner)
    if power is not None:
        sign, coefficient, base, exponent = power.groups()
        times = f"{coefficient}\N{MULTIPLICATION SIGN}" if coefficient else ""
        return f"{MINUS if sign else ''}{times}{base}{exponent.translate(SUPERSCRIPTS)}"
    if _NUMBER.fullmatch(inner):
        return inner.replace("-", MINUS)
    return label


@functools.cache
def _plain_log_formatter():
    """The class of :func:`plain_log_labels`' formatters (made on first use: matplotlib is imported only to draw)."""
    from matplotlib.ticker import Formatter

    class PlainLogLabels(Formatter):
        """Writes what ``inner`` (a log formatter) writes, through :func:`plain_label`."""

        def __init__(self, inner):
            self.inner = inner

        def set_axis(self, axis):
            self.axis = axis
            self.inner.set_axis(axis)

        def set_locs(self, locs):
            self.inner.set_locs(locs)

        def __call__(self, x, pos=None):
            return plain_label(self.inner(x, pos))

        def get_offset(self):
            return self.inner.get_offset()

        def format_data(self, value):
            return self.inner.format_data(value)

        def format_data_short(self, value):
            return self.inner.format_data_short(value)

    return PlainLogLabels


def plain_log_labels(axes) -> None:
    """Give the major and minor tick labels of every log or symlog axis of ``axes`` in plain text (call after
    ``set_xscale``/``set_yscale``, which set new formatters)."""
    from matplotlib.ticker import LogFormatterMathtext

    for axis in (axes.xaxis, axes.yaxis):
        for formatter, setter in ((axis.get_major_formatter(), axis.set_major_formatter),
                                  (axis.get_minor_formatter(), axis.set_minor_formatter)):
            if isinstance(formatter, LogFormatterMathtext):
                setter(_plain_log_formatter()(formatter))


TITLE_Y = 1.0
"""Where :func:`set_title` puts a title: the top of its axes (plus matplotlib's title pad), as the search does."""


def set_title(axes, text: str, **style):
    """``axes.set_title(text, **style)`` at :data:`TITLE_Y`, without matplotlib's search for a free place
    (:func:`png` moves it where an offset text overlaps it)."""
    return axes.set_title(text, y=TITLE_Y, **style)


def _raised_titles(figure) -> bool:
    """Move every pinned title that overlaps its y axis' offset text above it, by matplotlib's own rule
    (``Axes._update_title_position``): its bottom at the offset text's top.  True if one moved."""
    from matplotlib.transforms import Bbox

    renderer = figure.canvas.get_renderer()
    moved = False
    for axes in figure.axes:
        offset = axes.yaxis.offsetText
        if not (axes.get_visible() and offset.get_visible() and offset.get_text()):
            continue
        box = offset.get_window_extent(renderer)
        title = axes.title  # the centre title: the only one the report's figures set
        if title.get_text() and Bbox.intersection(box, title.get_window_extent(renderer)) is not None:
            x, _ = title.get_position()
            top = max(box.ymax, axes.bbox.ymax)
            for attempt in range(2):  # as matplotlib: once more if the first move left it short
                low = title.get_window_extent(renderer).ymin
                if low >= top:
                    break
                target = top if attempt == 0 else 2 * top - low
                title.set_position((x, axes.transAxes.inverted().transform((0.0, target))[1]))
                moved = True
    return moved


def png(figure, dpi: int) -> bytes:
    """The figure as PNG bytes (:func:`ehspcs_sym.files.figure_png`), drawn again in the rare case that a
    title pinned by :func:`set_title` overlaps an offset text and had to move."""
    from ehspcs_sym.files import figure_png

    data = figure_png(figure, dpi=dpi)
    return figure_png(figure, dpi=dpi) if _raised_titles(figure) else data
