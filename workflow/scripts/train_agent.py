"""Train one DQN dispatcher (ma_dqn or sa_dqn) on one case and seed.

params: method (the reported method: ma_dqn, sa_dqn, ma_dqn_paper, sa_dqn_paper),
algorithm (ma_dqn or sa_dqn), profile (its hyperparameter profile), case (grid id), seed
(int), hyper (the resolved hyperparameters, as a dict), sa_max_actions (int).
threads: torch threads of the rule.
input: instance (JSON), placement (the optimiser's plan; its t=0 locations).
output: model, curve, hyper (run directory files), plan (SPEC section 8 CSV), row.
"""

import shutil
from pathlib import Path

from deepdispatch.agents.profiles import hyper_from_dict
from deepdispatch.agents.train import train
from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.plans import read_placement, read_plan, replay_plan
from deepdispatch.results import profit_row, write_row

with script_logging(snakemake) as log:
    p = snakemake.params
    inst = load_instance(snakemake.input.instance)
    placement = read_placement(snakemake.input.placement, inst)
    out_dir = Path(snakemake.output.model).parent
    hyper = hyper_from_dict(p.algorithm, dict(p.hyper), source=f"params of rule train_{p.method}")
    res = train(inst, p.algorithm, int(p.seed), out_dir, hyper, placement, profile=p.profile,
                threads=int(snakemake.threads), sa_max_actions=int(p.sa_max_actions))
    Path(snakemake.output.plan).parent.mkdir(parents=True, exist_ok=True)
    shutil.move(out_dir / "plan.csv", snakemake.output.plan)
    report = replay_plan(inst, read_plan(snakemake.output.plan, inst))
    if not report.ok:
        raise RuntimeError(f"{p.method} plan does not replay:\n{report.summary()}")
    log.info("%s on %s (seed %s): profit $%.2f, trained %.1f s", p.method, p.case, p.seed,
             report.profit, res.train_seconds)
    write_row(snakemake.output.row, profit_row(
        p.case, p.method, report.profit, seed=int(p.seed),
        train_seconds=round(res.train_seconds, 3), status="ok", reward=res.hyper["reward"],
        profile=res.hyper["profile"], timesteps=res.hyper["timesteps_trained"]))
