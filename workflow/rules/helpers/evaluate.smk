# Helpers of the evaluate stage (workflow/rules/evaluate.smk): every configured run's files.

import re


def replay_runs():
    """One record per configured run: case, method, seed, plan, row and instance paths."""
    runs = []
    for c in CASE_IDS:
        for m in case_methods(c):
            for plan, row in zip(run_paths("plans", m, c), run_paths("rows", m, c)):
                seed = re.search(r"/seed(\d+)/", plan)
                runs.append(
                    {
                        "case": c,
                        "method": m,
                        "seed": int(seed.group(1)) if seed else None,
                        "plan": plan,
                        "row": row,
                        "instance": f"results/instances/{c}.json",
                    }
                )
    return runs
