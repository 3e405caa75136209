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
- **The same text rasterised again.**  Laying out a string and rendering
  its glyphs costs about 70 us a character; the report's eight energy
  figures repeat most of their strings (tick labels of the time axis,
  titles, legends, stage names) at the very same places.  The canvas of
  :func:`new_canvas` remembers, for each string drawn at a position with a
  font, the glyph images Agg was handed, and hands over the same images when
  that string is drawn there again: the same pixels (tested byte for byte),
  a quarter less time for an energy figure.  Its renderer also answers
  matplotlib's question for a font's ascent, descent and line gap (asked for
  every text laid out, read from the font's tables each time) once per font
  and size, read the same way: another 10-15 % of an energy figure.
- **A legend placed twice.**  A legend at ``loc="best"`` searches for its
  place (every line's vertices counted inside each of nine candidate boxes)
  once when ``Legend.draw`` sizes its frame and again when it draws its
  box, from the same data: 6-9 % of an energy figure.  :func:`legend`
  keeps the first answer for the second within one drawing.
- **Ticks one by one.**  Each tick is an object of five artists, made with
  a deep copy of its marker, updated and drawn one by one.  Where no tick
  has a label (a log axis' minor ticks, the x axis of a panel above another)
  :func:`gathered_minor_ticks` and :func:`gathered_x_ticks` draw the marks
  and grid lines as two lines, the same pixels.
"""

from __future__ import annotations

import functools
import re

import numpy as np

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


def legend(axes, **style):
    """``axes.legend(**style)`` whose "best" place is searched for once per drawing of the legend, not twice.

    ``Legend.draw`` asks for the legend's offset when it sizes the frame and again when it draws the box;
    at ``loc="best"`` each asks ``_find_best_position``, which counts the vertices of every line of the
    axes inside each candidate box.  Nothing those counts read changes between the two (the axes' artists,
    the legend's size, the renderer), so the second call is handed the first's answer: the same place, the
    same pixels (tested).  The answers are forgotten before and after each drawing.  (Where matplotlib has
    no ``_find_best_position`` the legend is left as it is.)  Axes with nothing labelled get no legend (None).
    """
    if not axes.get_legend_handles_labels()[0]:
        return None  # nothing labelled (a model without [stages]): no legend, and no matplotlib warning that there is none
    made = axes.legend(**style)
    search = getattr(made, "_find_best_position", None)
    if search is None:
        return made
    draw = made.draw
    found: dict[tuple, tuple] = {}

    def best_position(width, height, renderer):
        key = (width, height, id(renderer))
        if key not in found:
            found[key] = search(width, height, renderer)
        return found[key]

    def drawn(renderer):
        found.clear()
        try:
            return draw(renderer)
        finally:
            found.clear()

    made._find_best_position = best_position
    made.draw = drawn
    return made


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


def _in_view(xaxis, locations: np.ndarray) -> np.ndarray:
    """The ``locations`` inside the axis' view interval, by the axis' own test (in its scale, a tolerance of
    1e-10 of the interval)."""
    low, high = sorted(xaxis.get_transform().transform(np.asarray(xaxis.axes.get_xlim(), dtype=float)))
    scaled = xaxis.get_transform().transform(locations)
    tolerance = 1e-10 * (high - low)
    return locations[(scaled >= low - tolerance) & (scaled <= high + tolerance)]


def _gathered(axes, tick, locations: np.ndarray) -> None:
    """Add to ``axes`` one line of ``tick``'s grid line and one of its tick mark at every x in ``locations``,
    styled, clipped and ordered as the tick's own (the grid line first, at the axis' zorder)."""
    from matplotlib.lines import Line2D

    grid, marks = Line2D([], []), Line2D([], [])
    marks.set_data(locations, np.zeros(len(locations)))
    breaks = np.full(len(locations), np.nan)
    grid.set_data(np.column_stack([locations, locations, breaks]).ravel(), np.tile([0.0, 1.0, np.nan], len(locations)))
    for line, model in ((grid, tick.gridline), (marks, tick.tick1line)):  # the order a tick draws its parts in
        axes.add_artist(line)  # which would clip it to the axes: the tick's own clipping is set after
        line.update_from(model)
        line.set_transform(model.get_transform())
        line.set_clip_path(model.get_clip_path())
        line.set_clip_box(model.get_clip_box())
        line.set_zorder(axes.xaxis.get_zorder())
        line.set_visible(model.get_visible())


def gathered_minor_ticks(axes) -> bool:
    """Draw the x axis' minor ticks and grid lines as two lines instead of one tick object each.

    A log axis has eight minor ticks a decade; each is a tick object of five
    artists, made (with a deep copy of its marker) and laid out one by one.
    Here one minor tick is made to take its style from (size, width, colours,
    grid style, clipping, as the axis would give every one), the tick marks
    are then one line of that marker at every minor location in the view and
    the grid lines one line broken between locations, at the zorder the ticks
    have, and the axis itself draws no minor ticks.  Only where no minor tick
    has a label (a log axis over more than a decade or so); returns whether
    the ticks were gathered.  Call once the limits are final, once for an
    axes (the axis is left without minor ticks of its own: not for an axes
    a painter draws on again).
    """
    from matplotlib.ticker import NullLocator

    xaxis = axes.xaxis
    locations = _in_view(xaxis, np.asarray(xaxis.get_minorticklocs(), dtype=float))
    if any(xaxis.get_minor_formatter().format_ticks(locations)):
        return False
    (tick,) = xaxis.get_minor_ticks(1)
    _gathered(axes, tick, locations)
    xaxis.set_minor_locator(NullLocator())
    return True


def unlabelled_x_ticks(axes) -> None:
    """Give ``axes`` an x axis that makes no major tick objects (:func:`gathered_x_ticks` draws its ticks):
    for a panel above others that shares their x axis and shows no x tick labels.  Its limits stay shared;
    its ticker (locator and formatter, which sharing also shares) becomes its own."""
    from matplotlib.axis import Ticker
    from matplotlib.ticker import NullFormatter, NullLocator

    axes.xaxis.major = Ticker()
    axes.xaxis.set_major_locator(NullLocator())
    axes.xaxis.set_major_formatter(NullFormatter())


def gathered_x_ticks(axes) -> None:
    """Draw the major x ticks and grid lines of ``axes`` (made by :func:`unlabelled_x_ticks`) where the axis'
    default locator puts them, as two lines (:func:`gathered_minor_ticks`), with no labels.  Call once the
    limits are final and the grid is set."""
    from matplotlib.ticker import AutoLocator

    locator = AutoLocator()  # what a linear axis' default locator gives for this axis' view and length
    locator.set_axis(axes.xaxis)
    (tick,) = axes.xaxis.get_major_ticks(1)
    _gathered(axes, tick, _in_view(axes.xaxis, np.asarray(locator(), dtype=float)))


def _font_height_metrics(prop, dpi: float) -> tuple:
    """``(ascent, descent, line gap)`` in pixels of the font ``prop`` names, as ``Text._get_layout`` reads them
    (matplotlib 3.11): the OS/2 table's typographic values, else the hhea table's, scaled by the size and
    ``dpi``; ``(None, None, None)`` (matplotlib measures "lp" instead) where neither table is there or the
    font cannot be looked up this way."""
    from matplotlib.font_manager import fontManager, get_font

    try:
        font = get_font(fontManager._find_fonts_by_props(prop))
    except AttributeError:  # another matplotlib: let it measure as it does
        return None, None, None
    for table_name, gap_key, ascent_key, descent_key in (("OS/2", "sTypoLineGap", "sTypoAscender", "sTypoDescender"),
                                                          ("hhea", "lineGap", "ascent", "descent")):
        table = font.get_sfnt_table(table_name)
        if table is None:
            continue
        scale = 1 / font.get_sfnt_table("head")["unitsPerEm"] * prop.get_size_in_points() * dpi / 72
        return table[ascent_key] * scale, -table[descent_key] * scale, table[gap_key] * scale
    return None, None, None


@functools.cache
def _text_caching_canvas():
    """The canvas class of :func:`new_canvas` (made on first use: matplotlib is imported only to draw)."""
    import matplotlib as mpl
    from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg

    class GlyphRecorder:
        """Stands in for Agg's renderer while one string is drawn: records each glyph image handed to it (and
        hands it on); any other call makes the string one not to remember."""

        def __init__(self, agg):
            self.agg, self.glyphs, self.complete = agg, [], True

        def draw_text_image(self, image, x, y, angle, gc):
            try:
                self.glyphs.append((np.array(image, dtype=np.uint8, copy=True), x, y, angle))
            except (TypeError, ValueError):  # an image numpy cannot copy: draw it, remember nothing
                self.complete = False
            return self.agg.draw_text_image(image, x, y, angle, gc)

        def __getattr__(self, name):
            self.complete = False
            return getattr(self.agg, name)

    class TextCachingRenderer(RendererAgg):
        """``RendererAgg`` that draws a plain string drawn before at the same place with the same font from the
        glyph images it drew then (colour, alpha and clipping come from the new call's graphics context, as
        Agg applies them when it blends the images)."""

        def __init__(self, width, height, dpi):
            super().__init__(width, height, dpi)
            self.drawn_texts: dict[tuple, list] = {}
            self.font_heights: dict[tuple, tuple] = {}

        def _get_font_height_metrics(self, prop):
            """The ascent, descent and line gap ``Text`` lays a line out with (matplotlib asks a renderer that
            has this method; else it reads them from the font's SFNT tables for every text), read the same way
            once for a font and size."""
            key = (prop.copy(), self.dpi,
                   *(tuple(mpl.rcParams[f"font.{family}"]) for family in prop.get_family() if f"font.{family}" in mpl.rcParams))
            if key not in self.font_heights:
                self.font_heights[key] = _font_height_metrics(prop, self.dpi)
            return self.font_heights[key]

        def draw_text(self, gc, x, y, s, prop, angle, ismath=False, mtext=None):
            if ismath:
                return super().draw_text(gc, x, y, s, prop, angle, ismath, mtext)
            key = (s, x, y, angle, prop.copy(), gc.get_antialiased(), self.dpi,
                   *(mpl.rcParams[name] for name in ("text.hinting", "text.hinting_factor", "text.kerning_factor")),
                   *(tuple(mpl.rcParams[f"font.{family}"]) for family in prop.get_family() if f"font.{family}" in mpl.rcParams),
                   *(repr(getattr(mtext, name)()) for name in ("get_fontfeatures", "get_language") if hasattr(mtext, name)))
            glyphs = self.drawn_texts.get(key)
            if glyphs is not None:
                for image, gx, gy, gangle in glyphs:
                    self._renderer.draw_text_image(image, gx, gy, gangle, gc)
                return None
            agg = self._renderer
            recorder = self._renderer = GlyphRecorder(agg)
            try:
                super().draw_text(gc, x, y, s, prop, angle, ismath, mtext)
            finally:
                self._renderer = agg
            if recorder.complete:
                self.drawn_texts[key] = recorder.glyphs
            return None

    class TextCachingCanvas(FigureCanvasAgg):
        """An Agg canvas whose renderer is a :class:`TextCachingRenderer`, kept while the size and dpi are."""

        def get_renderer(self):
            width, height = self.get_width_height(physical=True)
            key = width, height, self.figure.dpi
            if getattr(self, "_text_caching_key", None) != key:
                self.renderer = TextCachingRenderer(width, height, self.figure.dpi)
                self._text_caching_key = key
            return self.renderer

    return TextCachingCanvas


def new_canvas(figure):
    """Put ``figure`` on an Agg canvas that draws a string it drew before at the same place from the same glyph
    images (for a figure drawn again and again, as a painter's); returns the canvas."""
    return _text_caching_canvas()(figure)
