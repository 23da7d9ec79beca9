"""The README's first-screen pictures, made from a built report (``make readme-figures`` after ``make demo``).

The README shows what ``make demo`` gives: its coverage-vs-time figure and one qualitative prediction
grid. They are committed as small PNGs under ``docs/``, so they are written by the project from a real
report (never drawn by hand) and kept small (downsized to ``max_width`` pixels, palette-quantised): a
clone stays light and the README still loads quickly.

    python -m sensemap_bench.report.readme_figures [--report reports/demo] [--out docs]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from PIL import Image

#: report figure (under ``<report>/figures/``) -> README picture (under ``--out``)
PICTURES: dict[str, str] = {
    "fig7_coverage.png": "demo_coverage.png",
    "qualitative_prediction.png": "demo_predictions.png",
}


def shrink(src: Path, dst: Path, max_width: int = 900, colors: int = 128) -> Path:
    """Write ``src`` to ``dst`` at most ``max_width`` wide (aspect kept), with an adaptive palette of
    ``colors`` colours (maps and line plots keep their look at a fraction of the bytes)."""
    with Image.open(src) as im:
        im = im.convert("RGB")
        if im.width > max_width:
            im = im.resize((max_width, round(im.height * max_width / im.width)), Image.Resampling.LANCZOS)
        small = im.quantize(colors=colors, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_suffix(".tmp.png")
    small.save(tmp, optimize=True)
    tmp.replace(dst)
    return dst


def write_readme_figures(report: Path, out: Path, max_width: int = 900) -> list[Path]:
    """The README pictures from ``report`` (a ``reports/<study>`` folder) into ``out``; a figure the
    report lacks is an error naming it (the study has no explore or training run with images)."""
    figures = Path(report) / "figures"
    missing = [name for name in PICTURES if not (figures / name).is_file()]
    if missing:
        raise FileNotFoundError(
            f"{figures}: no {', '.join(missing)}; build the report first (make demo, or make report after "
            "training and exploration runs)"
        )
    return [shrink(figures / name, Path(out) / target, max_width) for name, target in PICTURES.items()]


def main(argv: list[str] | None = None) -> int:
    """Command line: write the README pictures; returns the exit code."""
    from sensemap_bench.config import project_root

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--report", type=Path, default=project_root() / "reports" / "demo")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[2] / "docs")
    ap.add_argument("--max-width", type=int, default=900)
    args = ap.parse_args(argv)
    try:
        paths = write_readme_figures(args.report, args.out, args.max_width)
    except FileNotFoundError as exc:
        print(f"readme figures: {exc}", file=sys.stderr)
        return 1
    for path in paths:
        print(f"{path}  ({path.stat().st_size / 1024:.0f} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
