"""The semi-supervised study's tables, from the run folders of scripts/ssl-study.sh.

The folders are OUT/<arm>/<planner>/seed_<seed>/, each with the run's metrics.csv.

Per arm and planner, over the finished seeds: the final test mIoU (mean ± std), its share of
the full-label arm's under the same planner, the human-labelled images and pixels and the
pseudo-labelled images and pixels of the last retraining (mean), and the final per-class IoU.
A run counts as finished once its metrics.csv holds MISSIONS missions; others are listed as
unfinished. Standard library only.

Usage: python3 tools/ssl_study_table.py OUT [--missions 5]"""

import argparse
import csv
import pathlib
import statistics
import sys

ARMS = ("full", "sparse", "pseudo")
PLANNERS = ("fixed-horizon", "ssl-frontier")
CLASSES = ("impervious", "building", "low veg.", "tree", "car", "clutter")


def final_row(run: pathlib.Path, missions: int):
    """The last mission's row of a finished run's metrics.csv, or None."""
    path = run / "metrics.csv"
    if not path.is_file():
        return None
    rows = [r for r in csv.DictReader(path.open()) if r["mission"] != "pretrained"]
    return rows[-1] if len(rows) >= missions else None


def mean_std(values):
    mean = statistics.fmean(values)
    std = statistics.stdev(values) if len(values) > 1 else 0.0
    return mean, std


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=pathlib.Path)
    parser.add_argument("--missions", type=int, default=5)
    args = parser.parse_args()
    if not args.out.is_dir():
        print(f"error: {args.out} is not a folder", file=sys.stderr)
        return 1
    finals, unfinished = {}, []
    for arm in ARMS:
        for planner in PLANNERS:
            folder = args.out / arm / planner
            for run in sorted(folder.glob("seed_*")) if folder.is_dir() else []:
                row = final_row(run, args.missions)
                if row is None:
                    unfinished.append(str(run))
                else:
                    finals.setdefault((arm, planner), []).append((run.name, row))
    print("| arm | planner | seeds | final mIoU [%] | of full labels | human images | "
          "human pixels | pseudo images | pseudo pixels |")
    print("|---|---|---|---|---|---|---|---|---|")
    for planner in PLANNERS:
        full = finals.get(("full", planner))
        full_miou = statistics.fmean(float(r["miou"]) for _, r in full) if full else None
        for arm in ARMS:
            runs = finals.get((arm, planner))
            if not runs:
                continue
            rows = [r for _, r in runs]
            miou, std = mean_std([100 * float(r["miou"]) for r in rows])
            share = f"{miou / (100 * full_miou):.1%}" if full_miou else "-"
            avg = lambda key: statistics.fmean(float(r.get(key) or 0) for r in rows)  # noqa: E731
            seeds = ",".join(name.removeprefix("seed_") for name, _ in runs)
            print(f"| {arm} | {planner} | {seeds} | {miou:.2f} ± {std:.2f} | {share} | "
                  f"{avg('labelled_images'):.0f} | {avg('labelled_pixels'):,.0f} | "
                  f"{avg('pseudo_images'):.0f} | {avg('pseudo_pixels'):,.0f} |")
    print()
    print("| arm | planner | " + " | ".join(CLASSES) + " |")
    print("|---|---|" + "---|" * len(CLASSES))
    for planner in PLANNERS:
        for arm in ARMS:
            rows = [r for _, r in finals.get((arm, planner), [])]
            if not rows:
                continue
            cells = []
            for k in range(1, len(CLASSES) + 1):
                m, s = mean_std([100 * float(r[f"iou_{k}"]) for r in rows])
                cells.append(f"{m:.1f} ± {s:.1f}")
            print(f"| {arm} | {planner} | " + " | ".join(cells) + " |")
    if unfinished:
        print("\nunfinished: " + ", ".join(unfinished))
    return 0


if __name__ == "__main__":
    sys.exit(main())
