#!/usr/bin/env python3
"""What the map's pseudo labels teach: for runs with `annotations.pseudo.use_pseudo_labels`.

    .venv/bin/python tools/ssl_pseudo_labels.py RUN [RUN ...]

Per run, three markdown tables, one row per mission:
1. class shares of the pixels the retraining after that mission trained on as pseudo labels
   (`missions/mission_NN/pseudo_labels/*.png`), beside the human sparse labels and the ground
   truth of the labelled images (`training_set/`);
2. the mission's map against the world's labels: per class the share of the map's cells and
   their precision, over every observed cell and over the 5 % least uncertain observed cells,
   where the `uncertainty_random` sampler draws (it draws per image, this is the whole map);
3. the same map under class quotas (`distribution_alignment`'s rule, over map cells instead of
   image pixels): per class the share of the validation town's labels of those 5 % of cells,
   the least uncertain cells of that map class, and their precision.
The worlds are read from the run's cache (`cache_dir` of its config.yaml): the folder whose
world.yaml has the run's `simulator` (mission town) or `evaluation.simulator` (validation town)
gsd, range and synthetic town. Needs numpy, Pillow and PyYAML (the project's .venv has them).
"""
import glob
import math
import os
import sys

import numpy as np
import yaml
from PIL import Image

LEAST_UNCERTAIN = 0.05


def find_world(cache, sim):
    """The cached world folder generated from simulator section `sim`."""
    for path in sorted(glob.glob(os.path.join(cache, "world-*", "world.yaml"))):
        with open(path) as f:
            world = yaml.safe_load(f)
        if (
            world.get("gsd") == sim["gsd"]
            and world.get("world_range") == sim["world_range"]
            and world.get("synthetic") == sim["synthetic"]
        ):
            return os.path.dirname(path)
    sys.exit(f"ssl_pseudo_labels: no world in {cache} matches {sim['synthetic']} (run the run first)")


def world_labels(folder):
    """The world's class-index raster, decoded with its own palette."""
    with open(os.path.join(folder, "world.yaml")) as f:
        generic = yaml.safe_load(f)["generic"]
    names = [e["name"] for e in generic["palette"]]
    rgb = np.asarray(Image.open(os.path.join(folder, generic["path_to_anno"])).convert("RGB"))
    code = (rgb[..., 0].astype(np.int32) << 16) | (rgb[..., 1].astype(np.int32) << 8) | rgb[..., 2]
    labels = np.zeros(code.shape, np.int64)
    for k, e in enumerate(generic["palette"]):
        r, g, b = e["colour"]
        labels[code == ((r << 16) | (g << 8) | b)] = k
    return labels, names


def class_counts(images, classes):
    counts = np.zeros(classes, np.int64)
    for image in images:
        counts += np.bincount(image.ravel(), minlength=classes)[:classes]
    return counts[1:]  # class 0 is the ignore class


def share_row(title, counts):
    total = counts.sum()
    shares = " | ".join(f"{100 * c / total:.1f}" if total else "-" for c in counts)
    return f"| {title} | {shares} | {total:,} |"


def label_shares(run, classes, names):
    print("| labels | " + " | ".join(names[1:]) + " | pixels |")
    print("|---|" + "---|" * classes)
    annos = sorted(glob.glob(os.path.join(run, "training_set", "anno", "*.png")))
    truth = [np.asarray(Image.open(p)) for p in annos]
    print(share_row("ground truth of the labelled images", class_counts(truth, classes)))
    # gt_NNNNN.png's mask is anno_mask/gt_mask_NNNNN.npy.
    mask_dir = os.path.join(run, "training_set", "anno_mask")
    masks = [os.path.join(mask_dir, "gt_mask_" + os.path.basename(p)[3:-4] + ".npy") for p in annos]
    if annos and all(os.path.exists(m) for m in masks):
        sparse = [np.where(np.load(m), t, 0) for t, m in zip(truth, masks)]
        print(share_row("human sparse labels", class_counts(sparse, classes)))
    for folder in sorted(glob.glob(os.path.join(run, "missions", "mission_*", "pseudo_labels"))):
        pseudo = [np.asarray(Image.open(p)) for p in sorted(glob.glob(os.path.join(folder, "*.png")))]
        mission = os.path.basename(os.path.dirname(folder))
        print(share_row(f"pseudo labels after {mission}", class_counts(pseudo, classes)))


def cell(share, precision):
    return f"{share:.1f} / {precision:.0f}" if not math.isnan(precision) else f"{share:.1f} / -"


def map_tables(run, truth, val_shares, names):
    classes = len(names)
    head = " | ".join(f"{n}: share / precision [%]" for n in names[1:])
    least, quota = [], []
    for mission in sorted(glob.glob(os.path.join(run, "missions", "mission_*"))):
        mean = np.load(os.path.join(mission, "semantic_mean.npy"))
        uncertainty = np.load(os.path.join(mission, "uncertainty.npy"))
        hits = np.load(os.path.join(mission, "hits.npy"))
        if mean.shape[1:] != truth.shape:
            sys.exit(f"ssl_pseudo_labels: {mission}'s map is {mean.shape[1:]}, its world {truth.shape}")
        predicted = mean.argmax(0)
        seen = (hits > 0) & (predicted != 0)
        name = os.path.basename(mission)
        of_class = [seen & (predicted == k) for k in range(1, classes)]
        threshold = np.quantile(uncertainty[seen], LEAST_UNCERTAIN)
        for label, sel in (("observed", seen), ("5 % least uncertain", seen & (uncertainty <= threshold))):
            cells = []
            for k in range(1, classes):
                chosen = sel & of_class[k - 1]
                precision = 100 * np.mean(truth[chosen] == k) if chosen.any() else math.nan
                cells.append(cell(100 * chosen.sum() / sel.sum(), precision))
            accuracy = 100 * np.mean(truth[sel] == predicted[sel])
            least.append(f"| {name}, {label} | {sel.sum():,} | {accuracy:.1f} | " + " | ".join(cells) + " |")
        budget = LEAST_UNCERTAIN * seen.sum()
        cells, right, taken = [], 0, 0
        for k in range(1, classes):
            wanted = int(val_shares[k - 1] * budget)
            order = np.argsort(uncertainty[of_class[k - 1]], kind="stable")[:wanted]
            hit = truth[of_class[k - 1]][order] == k
            right, taken = right + hit.sum(), taken + len(order)
            precision = 100 * hit.mean() if len(order) else math.nan
            cells.append(cell(100 * len(order) / budget, precision))
        accuracy = f"{100 * right / taken:.1f}" if taken else "-"
        quota.append(f"| {name} | {accuracy} | " + " | ".join(cells) + " |")
    print("\nThe map against the world's labels (share of the cells / precision):\n")
    print(f"| map | cells | accuracy [%] | {head} |\n|---|---|---|" + "---|" * (classes - 1))
    print("\n".join(least))
    print("\nClass quotas from the validation town's label shares, over 5 % of the observed cells:\n")
    print(f"| map | accuracy [%] | {head} |\n|---|---|" + "---|" * (classes - 1))
    print("\n".join(quota))


def main(runs):
    if not runs:
        sys.exit(__doc__)
    for run in runs:
        with open(os.path.join(run, "config.yaml")) as f:
            cfg = yaml.safe_load(f)
        truth, names = world_labels(find_world(cfg["cache_dir"], cfg["simulator"]))
        validation, _ = world_labels(find_world(cfg["cache_dir"], cfg["evaluation"]["simulator"]))
        val_counts = np.bincount(validation.ravel(), minlength=len(names))[1 : len(names)]
        val_shares = val_counts / val_counts.sum()
        print(f"\n## {run}\n")
        label_shares(run, len(names), names)
        map_tables(run, truth, val_shares, names)


if __name__ == "__main__":
    main(sys.argv[1:])
