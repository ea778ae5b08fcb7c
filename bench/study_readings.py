"""Issue 16's study: every reading of the paper beside its printed numbers.

    .venv/bin/python bench/study_readings.py --docs --out study.md   # the tables of docs/model.md
    .venv/bin/python bench/study_readings.py --box --out box.md      # FORM over the design box
    .venv/bin/python bench/study_readings.py                         # quick (make bench)

``--docs``: Table 2 with the paper's 15,000 LHS samples per design, the type-I optima of
Table 4 by GA at 20 x 20 for every well-posed reading, then at the paper's 45 x 100 for
the final candidates (today's defaults and the nearest well-posed readings). Without it a
quick scale (3,000 samples, GA 12 x 10, no final run) checks that the study runs. Pure
library calls (flexrbo_ros.study.readings); every draw is seeded, so a run repeats
bit for bit.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

from flexrbo_ros.study.readings import (PREVIOUS, Reading, all_readings, box_check, render_box, render_markdown,
                                       run_study, table4)


def _final(study, readings, population: int, generations: int, log) -> object:
    """The study with Table 4 of ``readings`` recomputed at ``population x generations``."""
    results = []
    for r in study.results:
        if r.reading in readings:
            log(f"Table 4 ({population} x {generations}): {r.reading.label}")
            r = replace(r, table4=table4(r.reading.params(), population=population, generations=generations))
        results.append(r)
    return replace(study, results=tuple(results))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--docs", action="store_true", help="the documented scale (about 18 min on 2 cores)")
    ap.add_argument("--out", type=Path, help="write the markdown here (default: print it)")
    ap.add_argument("--candidates", type=int, default=3, help="nearest well-posed readings run at full scale")
    ap.add_argument("--box", action="store_true",
                    help="only FORM against MCS at 200 random designs for each motion-window reading")
    args = ap.parse_args(argv)
    samples, pop, gen = (15000, 20, 20) if args.docs else (3000, 12, 10)
    t0 = time.perf_counter()

    def log(message: str) -> None:
        print(f"[{time.perf_counter() - t0:6.0f} s] {message}", file=sys.stderr, flush=True)

    if args.box:
        readings: dict[tuple, Reading] = {}
        for r in all_readings():  # one per reliability key (the hub does not enter delta)
            if r.window == "motion":
                readings.setdefault(r.reliability_key, r)
        checks = {}
        for r in readings.values():
            log(f"design box: {r.label}")
            checks[r] = box_check(r.params())
        return _write("FORM against LHS (4,000 samples) at 200 random designs inside Table 6's bounds (seed 5)\n\n"
                      + render_box(checks).markdown() + "\n", args.out, log)
    study = run_study(samples=samples, population=pop, generations=gen, progress=log)
    today = PREVIOUS
    finals = [today, Reading.of()]  # before issue 16, the defaults, the nearest consistent and well-posed ones
    finals = list(dict.fromkeys(finals + [r.reading for r in study.ranked()[: args.candidates]]
                                + [r.reading for r in study.ranked(consistent=False)[:1]]))
    text = "## Reduced scale\n\n" + render_markdown(study)
    if args.docs:  # the finals alone, every Table 4 at the paper's scale
        full = _final(study, finals, 45, 100, log)
        study = replace(full, results=tuple(full.result(r) for r in finals))
        text += "\n## Final candidates at the paper's GA scale\n\n" + render_markdown(
            study, detail=finals, sections=("summary", "table4"))
    nearest = study.nearest()
    text += (f"\nNearest consistent reading: {nearest.reading.label} (overall {nearest.distances['overall']:.3f}; "
             f"before issue 16 {study.result(today).distances['overall']:.3f}).\n")
    return _write(text, args.out, log)


def _write(text: str, out: Path | None, log) -> int:
    if out:
        out.write_text(text)
        log(f"wrote {out}")
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
