"""The cheaper rendering of figures draws what matplotlib's own path draws.

Oracles: the PNG encoder against Pillow's decoder and against ``savefig``'s
pixels; the plain log labels against the mathtext labels matplotlib writes
(the same numbers, read back); the pinned titles against matplotlib's own
title placement, pixel for pixel, with and without an offset text in the way.
"""

from __future__ import annotations

import io
import math
import zlib

import numpy as np
import pytest
from PIL import Image

from ehspcs_sym.files import figure_png, png_bytes
from ehspcs_sym.report.plots import new_figure
from ehspcs_sym.report.rendering import plain_label, plain_log_labels, png, set_title


def _pixels(data: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGBA"))


@pytest.mark.parametrize("shape", [(1, 1), (7, 13), (64, 200)])
def test_png_bytes_decode_to_the_same_pixels(shape):
    """Random pixels (every byte value, so every wrap of the 'Up' filter), opaque and translucent."""
    rng = np.random.default_rng(shape[1])
    rgba = rng.integers(0, 256, size=(*shape, 4), dtype=np.uint8)
    translucent = png_bytes(rgba)
    assert Image.open(io.BytesIO(translucent)).mode == "RGBA"
    assert np.array_equal(_pixels(translucent), rgba)
    rgba[:, :, 3] = 255
    opaque = png_bytes(rgba)
    assert Image.open(io.BytesIO(opaque)).mode == "RGB"  # no alpha channel when every pixel is opaque
    assert np.array_equal(_pixels(opaque), rgba)


def _reference_idat(rgba: np.ndarray) -> bytes:
    """The IDAT payload by the PNG specification, row by row: 'Up' filter bytes (the row minus the one above,
    modulo 256, the first row against zeros), RGB when every alpha is 255, zlib at level 1."""
    pixels = rgba if (rgba[:, :, 3] != 255).any() else rgba[:, :, :3]
    previous = bytes(pixels.shape[1] * pixels.shape[2])
    stream = bytearray()
    for row in pixels:
        raw = row.tobytes()
        stream += b"\x02" + bytes((a - b) % 256 for a, b in zip(raw, previous))
        previous = raw
    return zlib.compress(bytes(stream), 1)


@pytest.mark.parametrize("alpha", [255, 254, None])
def test_png_bytes_are_the_specifications_encoding(alpha):
    """Byte for byte: an opaque image, one pixel at alpha 254 (RGBA), random alpha; from a strided view too
    (``pixels[::2, ::3]``, as an array handed in need not be contiguous)."""
    rng = np.random.default_rng(7)
    rgba = rng.integers(0, 256, size=(23, 31, 4), dtype=np.uint8)
    if alpha is not None:
        rgba[:, :, 3] = 255
        rgba[4, 6, 3] = alpha  # in the strided view too
    for pixels in (rgba, rgba[::2, ::3]):
        chunks, data, at = {}, png_bytes(pixels), 8
        while at < len(data):  # length, kind, payload, CRC of kind and payload
            length, kind = int.from_bytes(data[at:at + 4], "big"), data[at + 4:at + 8]
            chunks[kind] = data[at + 8:at + 8 + length]
            assert data[at + 8 + length:at + 12 + length] == zlib.crc32(kind + chunks[kind]).to_bytes(4, "big")
            at += 12 + length
        assert list(chunks) == [b"IHDR", b"tEXt", b"IDAT", b"IEND"]
        assert chunks[b"IHDR"][9] == (2 if alpha == 255 else 6)  # colour type: RGB or RGBA
        assert chunks[b"IDAT"] == _reference_idat(np.ascontiguousarray(pixels))


def test_a_figure_is_encoded_with_the_pixels_savefig_writes():
    figure = new_figure(4, 3)
    axis = figure.subplots()
    axis.plot(np.linspace(0, 1, 50), np.sin(np.linspace(0, 9, 50)), label="sine")
    axis.legend()
    reference = io.BytesIO()
    figure.savefig(reference, format="png", dpi=figure.dpi)
    assert np.array_equal(_pixels(figure_png(figure, dpi=int(figure.dpi))), _pixels(reference.getvalue()))


@pytest.mark.parametrize("label, plain", [
    (r"$\mathdefault{10^{-3}}$", "10⁻³"), (r"$\mathdefault{10^{12}}$", "10¹²"), (r"$\mathdefault{-10^{5}}$", "−10⁵"),
    (r"$\mathdefault{2\times10^{-1}}$", "2×10⁻¹"), (r"$\mathdefault{0}$", "0"), (r"$\mathdefault{-0.5}$", "−0.5"),
    ("", ""), (r"$\mathdefault{\alpha}$", r"$\mathdefault{\alpha}$"), ("1e6", "1e6"),
])
def test_plain_labels(label, plain):
    assert plain_label(label) == plain


_FROM_SUPERSCRIPT = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻", "0123456789-")


def _value(label: str) -> float:
    """A plain log label read back as a number (``2×10⁻¹`` -> 0.2)."""
    label = label.replace("\N{MINUS SIGN}", "-")
    sign = -1.0 if label.startswith("-") else 1.0
    label = label.lstrip("-")
    coefficient, _, power = label.rpartition("×") if "×" in label else ("1", "", label)
    if power[:2] == "10" and len(power) > 2:
        return sign * float(coefficient) * 10.0 ** int(power[2:].translate(_FROM_SUPERSCRIPT))
    return sign * float(label)


@pytest.mark.parametrize("scale, limits", [("log", (3e-2, 5e6)), ("log", (0.2, 0.9)), ("symlog", (-2e6, 3e5))])
def test_plain_log_labels_name_the_ticks_matplotlib_labels(scale, limits):
    """Every label matplotlib writes in mathtext is written in plain text with the same value, at the same
    ticks; the labels it leaves empty stay empty."""
    figure = new_figure(6, 3)
    ours, theirs = figure.subplots(1, 2)
    for axis in (ours, theirs):
        axis.set_xscale(scale, **({"linthresh": 1.0} if scale == "symlog" else {}))
        axis.set_xlim(*limits)
    plain_log_labels(ours)
    figure.canvas.draw()
    for ticks in ("get_majorticklabels", "get_minorticklabels"):
        mine, reference = getattr(ours.xaxis, ticks)(), getattr(theirs.xaxis, ticks)()
        assert [t.get_position() for t in mine] == [t.get_position() for t in reference]
        for a, b in zip(mine, reference):
            assert "$" not in a.get_text()
            assert (a.get_text() == "") == (b.get_text() == "")
            if b.get_text():
                x = b.get_position()[0]
                assert math.isclose(_value(a.get_text()), x, rel_tol=1e-9, abs_tol=0.0), (a.get_text(), x)
    assert any(t.get_text() for t in ours.xaxis.get_majorticklabels())


def _two_ways(title: str, scale: float, width: float):
    """(pixels with the title pinned by set_title and png, pixels with matplotlib's own title placement)."""
    drawn = []
    for pinned in (True, False):
        figure = new_figure(width, 2.5)
        axis = figure.subplots()
        axis.plot([0, 1, 2], np.array([0.0, 1.0, 3.0]) * scale)
        if pinned:
            set_title(axis, title, fontsize=10)
            drawn.append(_pixels(png(figure, int(figure.dpi))))
        else:
            axis.set_title(title, fontsize=10)
            drawn.append(_pixels(figure_png(figure, dpi=int(figure.dpi))))
    return drawn


@pytest.mark.parametrize("title, scale, width", [
    ("a short title", 1e6, 6.0),  # an offset text (1e6) far from the title
    ("a title long enough to reach the offset text at the left of the axes", 1e6, 3.0),  # overlapping: moved up
    ("a title long enough to reach the offset text at the left of the axes", 1.0, 3.0),  # no offset text
])
def test_a_pinned_title_is_where_matplotlib_puts_it(title, scale, width):
    pinned, placed = _two_ways(title, scale, width)
    assert np.array_equal(pinned, placed)


def test_the_overlapping_case_is_one_where_the_title_moves():
    """The second case above does exercise the move: pinned at the top without it, the picture differs."""
    figure = new_figure(3.0, 2.5)
    axis = figure.subplots()
    axis.plot([0, 1, 2], [0.0, 1e6, 3e6])
    set_title(axis, "a title long enough to reach the offset text at the left of the axes", fontsize=10)
    unmoved = _pixels(figure_png(figure, dpi=int(figure.dpi)))
    moved = _pixels(png(figure, int(figure.dpi)))
    assert not np.array_equal(unmoved, moved)


def _log_axes(limits, gather: bool):
    """(pixels, whether gathered) of a log-log plot over ``limits`` with major and minor grid lines."""
    from ehspcs_sym.report.rendering import gathered_minor_ticks

    figure = new_figure(5, 3)
    axis = figure.subplots()
    x = np.geomspace(*limits, 50)
    axis.loglog(x, 1 / (1 + x), linewidth=1.0)
    axis.grid(True, which="both", linewidth=0.3)
    gathered = gathered_minor_ticks(axis) if gather else False
    return _pixels(figure_png(figure, dpi=int(figure.dpi))), gathered


@pytest.mark.parametrize("limits, gathers", [((3e-2, 5e6), True), ((0.5, 40.0), True), ((2.0, 9.0), False)])
def test_gathered_minor_ticks_draw_what_the_ticks_draw(limits, gathers):
    """Oracle: the same axes with matplotlib's own minor ticks: the same pixels.  Over less than a decade the
    minor ticks have labels and are left to the axis."""
    gathered_pixels, gathered = _log_axes(limits, True)
    reference, _ = _log_axes(limits, False)
    assert gathered == gathers
    assert np.array_equal(gathered_pixels, reference)


def _text_figure(canvas_of, colour: str, values):
    """A figure with repeated strings (ticks, titles, a legend) drawn twice on one canvas, the second time with
    other data, another colour and a clipped text; the PNG bytes of both drawings."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(4, 3), dpi=110)
    canvas_of(figure)
    axis = figure.subplots()
    drawn = []
    for k, value in enumerate(values):
        for line in [*axis.lines]:
            line.remove()
        axis.plot([0, 1, 2], [0, value, 1], label=f"series {k % 2}")
        axis.set_title("the same title", color=colour if k else "black")
        label = axis.text(1.9, 0.5, "clipped at the right edge", clip_on=True)
        axis.text(0.1, 0.6, "two lines\nof a text", fontsize=7 + k, family="serif" if k % 2 else "sans-serif")
        axis.legend(loc="upper left")
        axis.set_xlabel("t [s]")
        drawn.append(figure_png(figure, dpi=110))
        label.remove()
    return drawn


def test_text_cached_canvas_draws_the_same_bytes_as_agg():
    """Oracle: matplotlib's own Agg canvas.  Strings drawn again at the same place (the title in a new colour,
    a clipped text, the legend) give the same PNG bytes as when Agg lays them out and renders them anew."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from ehspcs_sym.report.rendering import new_canvas

    values = [1.0, 1.0, 3.0, 1.0]
    cached = _text_figure(new_canvas, "red", values)
    plain = _text_figure(FigureCanvasAgg, "red", values)
    assert cached == plain
    assert cached[1] != cached[0]  # the colour of the second drawing is seen (not the glyphs' first colour)


def test_the_text_cache_is_used():
    """The second drawing of a figure hands Agg remembered glyphs: the renderer holds the strings it drew."""
    from ehspcs_sym.report.rendering import new_canvas

    figure = new_figure(3, 2)
    new_canvas(figure)
    figure.subplots().set_title("a title")
    figure_png(figure, dpi=110)
    texts = figure.canvas.get_renderer().drawn_texts
    assert any(key[0] == "a title" for key in texts) and all(glyphs for glyphs in texts.values())


def _shared_panels(gather: bool, seed: int):
    """(pixels) of three rows of panels sharing x, the upper rows' x ticks gathered or the axis' own."""
    from ehspcs_sym.report.rendering import gathered_x_ticks, unlabelled_x_ticks

    rng = np.random.default_rng(seed)
    figure = new_figure(6, 5)
    axes = figure.subplots(3, 2, sharex=True, squeeze=False)
    if gather:
        for upper in axes[:-1].flat:
            unlabelled_x_ticks(upper)
    t = np.linspace(-0.3, 1.7 + seed, 400)
    for k, axis in enumerate(axes.flat[:5]):  # the last panel empty, as for an odd number of signals
        axis.plot(t, np.cumsum(rng.normal(size=t.size)) * 10.0 ** k, linewidth=1.0)
        axis.grid(True, linewidth=0.3)
    if gather:
        for upper in axes[:-1].flat:
            gathered_x_ticks(upper)
    return _pixels(figure_png(figure, dpi=int(figure.dpi)))


@pytest.mark.parametrize("seed", [0, 3])
def test_gathered_x_ticks_of_upper_panels_draw_what_shared_ticks_draw(seed):
    """Oracle: the same panels with matplotlib's shared x ticks (the upper rows' labels hidden by sharing)."""
    assert np.array_equal(_shared_panels(True, seed), _shared_panels(False, seed))


@pytest.mark.parametrize("size, family", [(7, "sans-serif"), (10, "serif"), (13.5, "monospace")])
def test_font_height_metrics_lay_texts_out_as_matplotlib_does(size, family):
    """Oracle: matplotlib's own layout of the same texts on its Agg canvas (which reads the font's tables for
    every text): the same extents, one line and several."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ehspcs_sym.report.rendering import new_canvas

    extents = []
    for canvas_of in (new_canvas, FigureCanvasAgg):
        figure = Figure(figsize=(3, 2), dpi=110)
        canvas_of(figure)
        texts = [figure.text(0.1, 0.5, text, fontsize=size, family=family) for text in ("lp", "one\ntwo\nthree", "Ag")]
        renderer = figure.canvas.get_renderer()
        extents.append([t.get_window_extent(renderer).bounds for t in texts])
    assert extents[0] == extents[1]


def _legend_figure(place):
    """A figure whose legend's best place is not the first candidate (the data fill the upper right)."""
    figure = new_figure(6, 3)
    axis = figure.subplots()
    t = np.linspace(0.0, 1.0, 400)
    for k in range(3):
        axis.plot(t, np.exp(3 * t) + k, label=f"line {k}")
    axis.bar([0.1, 0.2], [5.0, 8.0], width=0.05, label="bars")
    place(axis)
    return figure


def test_a_best_legend_is_searched_for_once_per_drawing_and_drawn_where_matplotlib_puts_it(monkeypatch):
    from matplotlib.legend import Legend

    from ehspcs_sym.report.rendering import legend

    searches = []
    search = Legend._find_best_position
    monkeypatch.setattr(Legend, "_find_best_position", lambda self, *args: searches.append(args[:2]) or search(self, *args))
    theirs = figure_png(_legend_figure(lambda axis: axis.legend(fontsize=8)))
    assert len(searches) == 2  # matplotlib's own: twice in one drawing
    searches.clear()
    figure = _legend_figure(lambda axis: legend(axis, fontsize=8))
    ours = figure_png(figure)
    assert len(searches) == 1
    assert ours == theirs
    assert figure_png(figure) == theirs and len(searches) == 2  # drawn again: searched for again
