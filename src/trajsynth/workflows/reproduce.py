"""After ``dvc repro``: does this machine's rerun agree with the committed results, number by number?

    python -m trajsynth.workflows.reproduce                 # against HEAD; exit 1 when a number differs

For every metrics file the pipelines write and git tracks (each ``summary.json``, the files under
``reports/**/metrics/``, the real headline's ``headline.csv``), it compares the numbers in the working tree with those
of the committed revision and says for each one:

- ``identical``: bit for bit;
- ``within spread``: a headline number (or a summary number read from one) that moved no more than
  the seed spread allows (``reports/real/seed_spread.csv``: three sds of the difference of two
  training draws), or a number no draw moves that moved by no more than :data:`ROUNDING`;
- ``differs``: anything else, including a number for which no spread was measured (the single-split
  encoder and decoder of each pipeline) that is not identical.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import subprocess
from pathlib import Path

import pandas as pd

from ..evaluation.seed_spread import KEY
from ..paths import ROOT
from ..report.summary import headline_sources

ROUNDING = 1e-9  # relative: the golden check's tolerance for what no training draw moves
VERDICTS = ("identical", "within spread", "differs")
REAL = Path("reports") / "real"


def committed_text(root: Path, rev: str, path: str) -> str | None:
    """``path`` at ``rev`` in the git repository ``root``, or None where it is not there."""
    done = subprocess.run(["git", "show", f"{rev}:{path}"], cwd=root, capture_output=True, text=True)
    return done.stdout if done.returncode == 0 else None


def tracked_metrics(root: Path, rev: str) -> list[str]:
    """The metrics files ``rev`` tracks: every summary.json and reports/**/metrics/*.json."""
    out = subprocess.run(["git", "ls-tree", "-r", "--name-only", rev, "reports"], cwd=root, capture_output=True)
    names = out.stdout.decode().split()
    return sorted(n for n in names if n.endswith("summary.json") or ("/metrics/" in n and n.endswith(".json")))


def flatten(obj, prefix: str = "") -> dict[str, float]:
    """Every number in a JSON document, keyed by its path (``a/b/0``); booleans and text left out."""
    if isinstance(obj, dict):
        return {k: v for key, val in obj.items() for k, v in flatten(val, f"{prefix}{key}/").items()}
    if isinstance(obj, list):
        return {k: v for i, val in enumerate(obj) for k, v in flatten(val, f"{prefix}{i}/").items()}
    if isinstance(obj, int | float) and not isinstance(obj, bool):
        return {prefix.rstrip("/"): float(obj)}
    return {}


def headline_numbers(table: pd.DataFrame) -> dict[str, float]:
    """``method|protocol|metric|column`` -> value for the mean and interval of every headline row."""
    return {
        "|".join([*(str(r[k]) for k in KEY), col]): float(r[col])
        for _, r in table.iterrows()
        for col in ("mean", "ci_low", "ci_high")
    }


def tolerances(spread: pd.DataFrame | None, target: dict) -> dict[str, float]:
    """How far each headline number and each summary number read from one may move (the seed spread's
    tolerance of its row; an interval's ends move with its mean)."""
    if spread is None:
        return {}
    tol = {}
    metrics = f"{REAL / 'metrics' / 'headline.json'}:"  # the headline's fair means, as method/metric
    for _, r in spread.iterrows():
        for col in ("mean", "ci_low", "ci_high"):
            tol["|".join([*(str(r[k]) for k in KEY), col])] = float(r["tolerance"])
        if r["protocol"] == "fair":
            tol[f"{metrics}{r['method']}/{r['metric']}"] = float(r["tolerance"])
    summary = f"{REAL / 'summary.json'}:"
    for name, (method, metric, col) in headline_sources(target).items():
        key = f"{method}|fair|{metric}|{col}"
        if key in tol:
            tol[summary + name] = tol[key]
    return tol


def verdict(new: float, old: float, tolerance: float | None) -> str:
    if new == old or (math.isnan(new) and math.isnan(old)):
        return "identical"
    moved = abs(new - old)
    if tolerance is not None and moved <= max(tolerance, ROUNDING * max(1.0, abs(old))):
        return "within spread"
    return "differs"


def compare(root: Path = ROOT, rev: str = "HEAD") -> pd.DataFrame:
    """One row per committed number: file, key, committed, rerun, tolerance, verdict."""
    root = Path(root)
    spread_text = committed_text(root, rev, str(REAL / "seed_spread.csv"))
    spread = pd.read_csv(io.StringIO(spread_text)) if spread_text else None
    target_text = committed_text(root, rev, str(REAL / "target.json"))
    tol = tolerances(spread, json.loads(target_text) if target_text else {})
    rows = []

    def add(file: str, old: dict[str, float], new: dict[str, float], keyed: bool) -> None:
        for key, value in old.items():
            t = tol.get(key if keyed else f"{file}:{key}")
            rerun = new.get(key, float("nan"))
            rows.append((file, key, value, rerun, t, verdict(rerun, value, t) if key in new else "differs"))

    for file in tracked_metrics(root, rev):
        here = root / file
        new = flatten(json.loads(here.read_text())) if here.is_file() else {}
        add(file, flatten(json.loads(committed_text(root, rev, file))), new, keyed=False)
    headline = str(REAL / "headline.csv")
    old_text = committed_text(root, rev, headline)
    if old_text is not None:
        old = headline_numbers(pd.read_csv(io.StringIO(old_text)))
        here = root / headline
        new = headline_numbers(pd.read_csv(here)) if here.is_file() else {}
        add(headline, old, new, keyed=True)
    return pd.DataFrame(rows, columns=["file", "key", "committed", "rerun", "tolerance", "verdict"])


def render(table: pd.DataFrame, rev: str, limit: int = 40) -> str:
    counts = table.groupby("file")["verdict"].value_counts().unstack(fill_value=0).reindex(columns=VERDICTS)
    lines = [f"reproduction check against {rev}: {len(table)} numbers", counts.fillna(0).astype(int).to_string(), ""]
    moved = table[table.verdict != "identical"]
    for _, r in moved.head(limit).iterrows():
        t = "no spread measured" if pd.isna(r.tolerance) else f"tolerance {r.tolerance:.4g}"
        lines.append(
            f"{r.verdict}: {r.file} {r.key}: committed {r.committed:.6g}, rerun {r.rerun:.6g}"
            f" ({r.rerun - r.committed:+.3g}; {t})"
        )
    if len(moved) > limit:
        lines.append(f"... and {len(moved) - limit} more")
    n_bad = int((table.verdict == "differs").sum())
    lines.append(f"reproduction check: {'FAILED, ' + str(n_bad) + ' numbers differ' if n_bad else 'passed'}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rev", default="HEAD", help="the committed revision to compare with")
    parser.add_argument("--root", default=str(ROOT), help="the project (a git clone after dvc repro)")
    args = parser.parse_args(argv)
    table = compare(Path(args.root), args.rev)
    print(render(table, args.rev))
    return 1 if (table.verdict == "differs").any() else 0


if __name__ == "__main__":
    raise SystemExit(main())
