"""Improve one trained DQN dispatcher's plan by rollout (deepdispatch.agents.rollout).

params: method ({trained}_rollout), case, seed, passes, beam, local_search_evals (0: no
local search after the rollout), local_search_kick (> 0: iterated local search).
input: instance (JSON), qnet and hyper (the training run's network weights and record;
the run's placement).
output: plan (SPEC section 8 CSV), row (profit.csv row; train_seconds = the network's
training seconds, solve_seconds = the rollout's and local search's seconds; greedy_profit
and rollout_profit beside).
"""

import json
from pathlib import Path

from deepdispatch.agents.rollout import rollout_run
from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.plans import read_plan, replay_plan, write_plan
from deepdispatch.results import profit_row, write_row

with script_logging(snakemake) as log:
    p = snakemake.params
    inst = load_instance(snakemake.input.instance)
    run_dir = Path(snakemake.input.qnet).parent
    trained = json.loads(Path(snakemake.input.hyper).read_text())
    res = rollout_run(run_dir, inst, passes=int(p.passes), beam=int(p.beam),
                      local_search_evals=int(p.local_search_evals),
                      local_search_kick=int(p.local_search_kick))
    write_plan(snakemake.output.plan, inst, res.trajectory)
    report = replay_plan(inst, read_plan(snakemake.output.plan, inst))
    if not report.ok:
        raise RuntimeError(f"{p.method} plan does not replay:\n{report.summary()}")
    rollout_profit = res.profit if res.rollout_profit is None else res.rollout_profit
    log.info("%s on %s (seed %s): profit $%.2f (greedy $%.2f, rollout $%.2f), %d pass(es), %d "
             "completions, %d plans scored by the local search, %.1f s", p.method, p.case, p.seed,
             report.profit, res.base_profit, rollout_profit, res.passes, res.completions,
             res.search_evals, res.seconds)
    write_row(snakemake.output.row, profit_row(
        p.case, p.method, report.profit, seed=int(p.seed),
        train_seconds=float(trained["train_seconds"]), solve_seconds=round(res.seconds, 3),
        status="ok", reward=trained["reward"], profile=trained["profile"],
        timesteps=trained["timesteps_trained"], greedy_profit=round(res.base_profit, 6),
        rollout_profit=round(rollout_profit, 6), rollout_passes=res.passes,
        rollout_completions=res.completions, search_evals=res.search_evals,
        search_moves=res.search_moves))
