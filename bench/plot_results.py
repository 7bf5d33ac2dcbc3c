#!/usr/bin/python3
"""Charts of pathkd-bench's results.json, written next to it as PNGs.

usage: plot_results.py RESULTS_JSON OUT_DIR

  chart_frontier.png        build time against trace time, per scene, one point
                            per system and configuration (the speed/quality frontier)
  chart_accuracy.png        differing rays (vs Embree ROBUST, vs the oracle)
                            against trace throughput
  chart_build_scaling.png   build time against triangle count, log-log

Needs matplotlib (Debian's python3-matplotlib, for /usr/bin/python3).
"""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

SYSTEM_COLORS = {"pathkd": "tab:red", "embree": "tab:blue"}
EMBREE_MARKERS = {"LOW+DYNAMIC": "o", "LOW+DYNAMIC packet16": "P", "MEDIUM": "s", "HIGH": "^",
                  "MEDIUM+ROBUST (reference)": "D", "LOW+DYNAMIC geometry REFIT": "v"}


def label(r):
    return f"{r['system']} {r['config']}"


def marker(r):
    if r["system"] == "embree":
        return EMBREE_MARKERS.get(r["config"], "x")
    return "*" if r.get("recommended") else "v"


def scenes_in_order(records):
    names = []
    for r in records:
        if r["scene"] not in names:
            names.append(r["scene"])
    return names


def positive(v):
    return v is not None and v > 0


def frontier(records, meta, path):
    scenes = scenes_in_order(records)
    cols = min(3, max(1, len(scenes)))
    rows = math.ceil(len(scenes) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 4.2 * rows), squeeze=False)
    for ax in axes.flat[len(scenes):]:
        ax.axis("off")
    for ax, scene in zip(axes.flat, scenes):
        rs = [r for r in records if r["scene"] == scene]
        low = [r["build_ms_median"] for r in rs if r["config"] == "LOW+DYNAMIC"]
        for r in rs:
            x = r["build_ms_median"]
            if r["config"] == "LOW+DYNAMIC packet16" and low:
                x = low[0]  # the same builder, measured in the LOW+DYNAMIC row
            y = r["primary_ms"] + r["incoherent_ms"]
            if not (positive(x) and positive(y)):
                continue
            ax.scatter([x], [y], color=SYSTEM_COLORS.get(r["system"], "gray"), marker=marker(r),
                       s=70 if r.get("recommended") else 36, zorder=3)
            ax.annotate(r["config"].replace(" (reference)", ""), (x, y), fontsize=6,
                        xytext=(3, 3), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"{scene} ({rs[0]['triangles']:,} tris)", fontsize=9)
        ax.set_xlabel("build ms (median of rebuilds)", fontsize=8)
        ax.set_ylabel("trace ms: primary + incoherent, closest", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.tick_params(labelsize=7)
    handles = [plt.Line2D([], [], color=c, marker="o", linestyle="", label=s)
               for s, c in SYSTEM_COLORS.items()]
    fig.legend(handles=handles, loc="upper right")
    fig.suptitle(f"Build against trace, lower-left is better ({meta.get('date', '')}, "
                 f"{meta.get('threads', '?')} threads)")
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def accuracy(records, meta, path):
    fig, axes = plt.subplots(1, 2, figsize=(13, 5))
    scenes = scenes_in_order(records)
    floor = 1e-7  # a rate of 0 is drawn here, on the log axis
    for ax, key, title in ((axes[0], "mismatch_rate", "vs Embree ROBUST (all rays)"),
                           (axes[1], "oracle_mismatch_rate", "vs double-precision oracle (subsample)")):
        for r in records:
            if r.get("reference") and key == "mismatch_rate":
                continue
            x = r["incoherent_mrays"]
            if not positive(x):
                continue
            y = max(r[key], floor)
            ax.scatter([x], [y], color=SYSTEM_COLORS.get(r["system"], "gray"), marker=marker(r),
                       s=40, alpha=0.8)
        ax.axhline(floor, color="gray", linewidth=0.8, linestyle=":")
        ax.annotate("zero differing rays", (0.01, floor), xycoords=("axes fraction", "data"),
                    fontsize=7, va="bottom")
        ax.set_yscale("log")
        ax.set_xscale("log")
        ax.set_xlabel("incoherent closest-hit Mrays/s (median)")
        ax.set_ylabel("share of rays with a differing hit")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
    handles = [plt.Line2D([], [], color=c, marker="o", linestyle="", label=s)
               for s, c in SYSTEM_COLORS.items()]
    handles += [plt.Line2D([], [], color="gray", marker=m, linestyle="", label=f"embree {n}")
                for n, m in EMBREE_MARKERS.items()]
    handles += [plt.Line2D([], [], color="gray", marker="*", linestyle="", label="pathkd default"),
                plt.Line2D([], [], color="gray", marker="v", linestyle="", label="pathkd sweep")]
    axes[1].legend(handles=handles, fontsize=7, loc="upper right")
    fig.suptitle(f"Accuracy against speed, {len(scenes)} scenes ({meta.get('date', '')})")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def build_scaling(records, meta, path):
    fig, ax = plt.subplots(figsize=(8, 6))
    series = {}
    for r in records:
        if r["system"] == "pathkd" and not r.get("recommended"):
            continue
        if r["system"] == "embree" and r["config"] == "LOW+DYNAMIC packet16":
            continue  # same builder as LOW+DYNAMIC
        series.setdefault(label(r), []).append(r)
    for name, rs in sorted(series.items()):
        rs = sorted((r for r in rs if positive(r["build_ms_median"])), key=lambda r: r["triangles"])
        if not rs:
            continue
        xs = [r["triangles"] for r in rs]
        ys = [r["build_ms_median"] for r in rs]
        color = SYSTEM_COLORS.get(rs[0]["system"], "gray")
        ax.plot(xs, ys, marker=marker(rs[0]), color=color, linestyle="" if len(xs) < 2 else ":",
                alpha=0.9, label=name.replace(" (reference)", ""))
        if rs[0].get("recommended"):
            for r in rs:
                ax.annotate(r["scene"], (r["triangles"], r["build_ms_median"]), fontsize=7,
                            xytext=(3, -9), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("triangles")
    ax.set_ylabel("build ms (median of rebuilds after a vertex update)")
    ax.set_title(f"Build time against scene size ({meta.get('date', '')}, "
                 f"{meta.get('threads', '?')} threads)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    with open(argv[1]) as f:
        doc = json.load(f)
    records = doc.get("records", [])
    meta = doc.get("meta", {})
    out = argv[2]
    os.makedirs(out, exist_ok=True)
    if not records:
        print("plot_results.py: no records", file=sys.stderr)
        return 1
    charts = {"chart_frontier.png": frontier, "chart_accuracy.png": accuracy,
              "chart_build_scaling.png": build_scaling}
    for name, fn in charts.items():
        fn(records, meta, os.path.join(out, name))
        print(f"plot_results.py: wrote {os.path.join(out, name)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
