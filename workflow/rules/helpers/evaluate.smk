# Helpers of the evaluate stage (workflow/rules/evaluate.smk): every configured run's files.

import re


def replay_runs(regime=None):
    """One record per configured run: case, method, seed, plan, row and instance paths
    (regime=REGIME: the study regime's runs, on its instances)."""
    runs = []
    for c in CASE_IDS:
        for m in case_methods(c):
            if regime is not None and m not in config["study_regime"]["methods"]:
                continue
            folder = c if regime is None else f"{regime}/{c}"
            for plan, row in zip(run_paths("plans", m, folder), run_paths("rows", m, folder)):
                seed = re.search(r"/seed(\d+)/", plan)
                runs.append(
                    {
                        "case": c,
                        "method": m,
                        "seed": int(seed.group(1)) if seed else None,
                        "plan": plan,
                        "row": row,
                        "instance": f"results/instances/{folder}.json",
                    }
                )
    return runs
