"""curves.png: every loss of log.jsonl over the steps, one panel per task (matplotlib, Agg)."""
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import FormatStrFormatter, NullFormatter  # noqa: E402

PANELS = ("total", "depth", "seg", "pose", "det")


def read_log(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def plot_curves(log_path, png_path):
    rows = [r for r in read_log(log_path) if "step" in r and "loss" in r]
    panels = [p for p in PANELS if any(p in r["loss"] for r in rows)]
    if not panels:
        return False
    fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 3.2), squeeze=False)
    for ax, p in zip(axes[0], panels):
        keys = sorted({k for r in rows for k in r["loss"] if k == p or k.startswith(p + "_")})
        for k in keys:
            pts = [(r["step"], r["loss"][k]) for r in rows if k in r["loss"]]
            ax.plot([s for s, _ in pts], [v for _, v in pts], label=k, lw=1.2 if k == p else 0.7)
        ax.set_title(p)
        ax.set_xlabel("step")
        ax.set_yscale("log")
        # plain numbers (not 5.6x10^0); minor ticks labelled only within one decade
        lo, hi = ax.get_ylim()
        ax.yaxis.set_major_formatter(FormatStrFormatter("%.3g"))
        ax.yaxis.set_minor_formatter(FormatStrFormatter("%.3g") if hi < 10 * lo else NullFormatter())
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(png_path, dpi=100)
    plt.close(fig)
    return True
