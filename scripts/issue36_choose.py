"""Issue 36's final choice, by the rule written down before the last arms were scored (docs/results.md):
among each group of candidate runs, the best average success on all 40 development seeds (``RUN/eval_dev40``,
120 rollouts), plate_stack's success breaking a tie, then the order given. Prints the chosen run of each group,
space-separated, for ``bash scripts/issue36_final.sh $(python scripts/issue36_choose.py)``, and says on stderr
what it compared. Refuses a candidate whose 40-seed evaluation is missing or unfinished: a choice between
candidates scored on different seeds is not the rule.

    python scripts/issue36_choose.py [--video RUN ...] [--novideo RUN ...]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

VIDEO = ["runs/v3/rolling", "runs/v3/rolling_more"]  # the paper's Rolling-WAM: B, then the more-layouts run
NOVIDEO = ["runs/v3/rolling_novideo", "runs/v3/rolling_novideo_s1"]  # the ablation's two training seeds
ROLLOUTS = 120  # 3 tasks x 40 development seeds


def score(run: str) -> tuple[int, int]:
    """(successes over the 120 rollouts, plate_stack successes) of ``run``'s 40-development-seed evaluation."""
    path = Path(run) / "eval_dev40" / "results.json"
    if not path.is_file():
        raise SystemExit(f"{path}: missing; run bash scripts/issue36_dev40.sh {run} first")
    res = json.loads(path.read_text())
    tasks = res["summary"]["rolling"]["tasks"]
    n = sum(t["rollouts"] for t in tasks.values())
    if res.get("seed_set") != "dev" or n != ROLLOUTS:
        raise SystemExit(f"{path}: {n} rollouts on seed set {res.get('seed_set')!r}; the rule compares "
                         f"{ROLLOUTS} on dev (seeds 0-39)")
    return sum(t["successes"] for t in tasks.values()), tasks["plate_stack"]["successes"]


def choose(runs: list[str]) -> str:
    """The best of ``runs`` by (all successes, plate_stack successes); the earlier one on a full tie."""
    scores = [score(r) for r in runs]
    best = max(range(len(runs)), key=lambda i: (scores[i], -i))
    for r, (all_, plate) in zip(runs, scores):
        mark = "  <- chosen" if r == runs[best] else ""
        print(f"[choose] {r}: {all_}/{ROLLOUTS} on dev seeds 0-39, plate_stack {plate}/40{mark}", file=sys.stderr)
    return runs[best]


def main(argv=None) -> list[str]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--video", nargs="+", default=VIDEO, help="the video candidates (default: %(default)s)")
    p.add_argument("--novideo", nargs="*", default=NOVIDEO, help="the no-video candidates (default: %(default)s)")
    args = p.parse_args(argv)
    chosen = [choose(args.video)] + ([choose(args.novideo)] if args.novideo else [])
    print(" ".join(chosen))
    return chosen


if __name__ == "__main__":
    main()
