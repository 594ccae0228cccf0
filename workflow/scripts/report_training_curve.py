"""Training curve of MA-DQN on the worked case, with the optimum's reward as reference."""

import json
from pathlib import Path

import pandas as pd

from deepdispatch.evaluate import load_study
from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.report.figures import optimum_reward, placeholder_figure, training_curve_figure
from deepdispatch.style import save_figure

with script_logging(snakemake) as log:
    p = snakemake.params
    if not snakemake.input.get("curves"):
        fig = placeholder_figure(f"No MA-DQN training configured for {p.case}.")
    else:
        study = load_study(Path(snakemake.input.study[0]).parent)
        inst = load_instance(snakemake.input.instance)
        opt = pd.read_csv(snakemake.input.opt_plan)
        hypers = [json.loads(Path(h).read_text()) for h in snakemake.input.hyper]
        rewards = sorted({h.get("reward", "paper") for h in hypers})
        reward = rewards[0] if len(rewards) == 1 else "mixed"
        opt_r = optimum_reward(inst, opt, reward)
        curves = {s: pd.read_csv(c) for s, c in zip(p.seeds, snakemake.input.curves, strict=True)}
        wc = study.meta.get("worked_case", {})
        note = None
        if wc.get("case") == p.case:
            note = (f"study ({study.figure_ref('training_curve')}): "
                    f"final {wc['ma_dqn_final_reward']:.2f}, "
                    f"optimum {wc['opt_reward']:.2f} (paper reward)")
        label = {"paper": "paper reward, Eq. 7 and 10",
                 "dollar": "profit / (C l_max)"}.get(reward, reward)
        log.info("optimum's %s reward on %s: %.4f", reward, p.case, opt_r)
        fig = training_curve_figure(curves, case=p.case, opt_reward=opt_r,
                                    opt_profit=float(opt["profit"].sum()), reward_label=label,
                                    window=p.window, study_note=note)
    save_figure(fig, snakemake.output.png, snakemake.output.pdf, dpi=p.dpi)
