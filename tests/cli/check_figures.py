#!/usr/bin/env python3
"""Checks figures as printed (docs/plot.md), reading the files themselves with the stdlib only.

  check_figures.py main OUT MAKEFILE   every figure of the main job (the FIGURES list of
                                       results/Makefile) in OUT/figures.json exists as PDF and PNG
                                       at its size; fonts; the Bode check of fig6-bode
  check_figures.py file FILE WIDTH_IN  one figure file (.pdf, .png or .svg) of that width

Oracles: the PDF's MediaBox (points, 72 per inch) and the PNG's IHDR (pixels) and pHYs (pixels
per metre) against the nominal width (3.5 in a column, 7.16 in a page) and 300 dpi; the font
sizes the PDF content streams select (Tf) against 8 pt; the H∞ error of reduced.json (SLICOT
AB13DD) against the frequency response the figure computed with numpy.
"""
import json
import re
import struct
import sys
import zlib

WIDTHS_IN = (3.5, 7.16)
DPI = 300
MIN_FONT_PT = 8.0
PT_TOL = 0.01    # MediaBox: matplotlib writes the size in points with several decimals
DPI_TOL = 0.01   # pHYs holds integer pixels per metre: 300 dpi -> 11811 /m = 299.9994 dpi
# A frequency response by numpy's LU solve against AB13DD's norm (relative accuracy 1e-10):
# both are accurate to ~1e-12 on these 5-12 state, well-conditioned regions; 1e-6 leaves room.
HINF_REL_TOL = 1e-6

failures = []


def check(ok, message):
    if not ok:
        failures.append(message)


def pdf_info(path):
    data = open(path, "rb").read()
    check(data.startswith(b"%PDF-"), f"{path}: not a PDF")
    pages = re.findall(rb"/Type\s*/Page\b(?!s)", data)
    boxes = re.findall(rb"/MediaBox\s*\[\s*([-\d.]+)\s+([-\d.]+)\s+([-\d.]+)\s+([-\d.]+)\s*\]", data)
    check(len(pages) == 1 and len(boxes) == 1, f"{path}: {len(pages)} pages, {len(boxes)} MediaBoxes; expected 1")
    x0, y0, x1, y1 = (float(v) for v in boxes[0])
    sizes = []
    for m in re.finditer(rb"stream\r?\n", data):
        body = data[m.end():]
        try:
            text = zlib.decompressobj().decompress(body)
        except zlib.error:
            continue
        sizes += [float(s) for s in re.findall(rb"/[^\s/]+\s+([\d.]+)\s+Tf\b", text)]
    return (x1 - x0) / 72.0, (y1 - y0) / 72.0, sizes


def png_info(path):
    data = open(path, "rb").read()
    check(data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG")
    pos, width, height, dpi = 8, None, None, None
    while pos + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height = struct.unpack(">II", body[:8])
        elif kind == b"pHYs":
            ppx, ppy, unit = struct.unpack(">IIB", body)
            check(unit == 1 and ppx == ppy, f"{path}: pHYs {ppx} x {ppy} unit {unit}; expected square pixels per metre")
            dpi = ppx * 0.0254
        pos += 12 + length
    check(dpi is not None, f"{path}: no pHYs chunk (resolution)")
    return width, height, dpi


def check_pdf(path, width_in, height_in=None):
    w, h, sizes = pdf_info(path)
    check(abs(w - width_in) * 72 <= PT_TOL, f"{path}: {w:.4f} in wide; expected {width_in} in")
    if height_in is not None:
        check(abs(h - height_in) * 72 <= PT_TOL, f"{path}: {h:.4f} in high; expected {height_in} in")
    check(sizes, f"{path}: no text (Tf) found in the content streams")
    if sizes:
        # The figures draw no mathtext (style.py: text.parse_math off), so every glyph is text
        # of its own size, and the PDF states it (the figure is drawn at 72 units per inch).
        check(min(sizes) >= MIN_FONT_PT - 1e-9,
              f"{path}: text of {min(sizes):g} pt; expected >= {MIN_FONT_PT:g} pt (sizes {sorted(set(sizes))})")
    return w, h


def check_png(path, width_in, height_in=None):
    px_w, px_h, dpi = png_info(path)
    if dpi is not None:
        check(abs(dpi - DPI) <= DPI_TOL, f"{path}: {dpi:.4f} dpi; expected {DPI}")
    # matplotlib sizes the canvas as int(inches * dpi) pixels (a rounding down of at most 1).
    check(abs(px_w - width_in * DPI) <= 1, f"{path}: {px_w} px wide; expected {width_in * DPI:g} ({width_in} in at {DPI} dpi)")
    if height_in is not None:
        check(abs(px_h - height_in * DPI) <= 1, f"{path}: {px_h} px high; expected {height_in * DPI:g}")


def check_svg(path, width_in):
    text = open(path, encoding="utf-8").read()
    m = re.search(r'<svg[^>]*\swidth="([\d.]+)pt"', text)
    check(m is not None, f"{path}: no width in pt on the svg element")
    if m:
        check(abs(float(m.group(1)) / 72 - width_in) * 72 <= PT_TOL,
              f"{path}: {float(m.group(1)) / 72:.4f} in wide; expected {width_in} in")


def makefile_figures(makefile):
    m = re.search(r"^FIGURES\s*:=\s*(.+)$", open(makefile).read(), re.M)
    if not m:
        sys.exit(f"error: {makefile}: no FIGURES := line")
    return m.group(1).split()


def check_main(out, makefile):
    manifest = json.load(open(f"{out}/figures.json"))
    check(manifest.get("schema") == "ffr.figures/1", f"{out}/figures.json: schema {manifest.get('schema')}")
    figures = manifest["figures"]
    expected = makefile_figures(makefile)
    check(sorted(figures) == sorted(expected),
          f"{out}/figures.json: figures {sorted(figures)}; expected the Makefile's {sorted(expected)}")
    for name, e in figures.items():
        check(any(abs(e["width_in"] - w) < 1e-9 for w in WIDTHS_IN),
              f"{name}: {e['width_in']} in wide; expected one of {WIDTHS_IN}")
        check(e["dpi"] == DPI, f"{name}: manifest dpi {e['dpi']}")
        check(e["min_font_pt"] is not None and e["min_font_pt"] >= MIN_FONT_PT,
              f"{name}: smallest font {e['min_font_pt']} pt; expected >= {MIN_FONT_PT:g}")
        check(sorted(e["files"]) == [f"{name}.pdf", f"{name}.png"], f"{name}: files {e['files']}")
        check_pdf(f"{out}/{name}.pdf", e["width_in"], e["height_in"])
        check_png(f"{out}/{name}.png", e["width_in"], e["height_in"])
    bode = figures.get("fig6-bode", {}).get("checks", {})
    check(len(bode) > 0, "fig6-bode: no Bode checks in the manifest")
    for region, c in bode.items():
        rel = abs(c["error_at_peak"] - c["error_hinf"]) / c["error_hinf"]
        check(rel <= HINF_REL_TOL, f"fig6-bode {region}: |G - Gr| at the reported peak "
              f"{c['error_at_peak']:.12e}; expected AB13DD's {c['error_hinf']:.12e} (rel. {rel:.1e})")
        check(c["grid_peak_error"] <= c["error_hinf"] * (1 + HINF_REL_TOL),
              f"fig6-bode {region}: the plotted error {c['grid_peak_error']:.6e} exceeds the H-inf "
              f"norm {c['error_hinf']:.6e}")
        check(c["error_hinf"] <= c["error_bound"] * (1 + 1e-9),
              f"fig6-bode {region}: H-inf error {c['error_hinf']:.6e} above its bound {c['error_bound']:.6e}")
    return len(figures)


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "main":
        n = check_main(sys.argv[2], sys.argv[3])
        what = f"{n} figures"
    elif len(sys.argv) == 4 and sys.argv[1] == "file":
        path, width = sys.argv[2], float(sys.argv[3])
        ext = path.rsplit(".", 1)[-1].lower()
        {"pdf": check_pdf, "png": check_png, "svg": check_svg}[ext](path, width)
        what = path
    else:
        sys.exit(__doc__)
    if failures:
        print("\n".join(failures))
        sys.exit(1)
    print(f"ok: {what}")


if __name__ == "__main__":
    main()
