# rules: train stage
# DQN dispatchers (SPEC section 6): MA-DQN on every case, SA-DQN on train.sa_dqn_cases,
# each also with the study's own recipe (ma_dqn_paper, sa_dqn_paper),
# one run per seed, from the optimiser's initial placement (the t=0 `location` column of
# results/plans/opt/{case}.csv). The profile (train.profile: a package profile of
# deepdispatch.agents.profiles, with the overrides of train.profiles) gives the
# hyperparameters; each job uses exactly `threads` torch threads.
# Library: deepdispatch.agents.train; script: workflow/scripts/train_agent.py

from dataclasses import asdict

from deepdispatch.agents.profiles import HYPER_CLASSES, TRAINED_METHODS, resolve_hyper, trained_method
from deepdispatch.config import parse_case


def _train_hyper(method):
    """The resolved hyperparameters as a dict (a params: value Snakemake can compare)."""
    algorithm, profile = trained_method(method, config["train"])
    return asdict(resolve_hyper(config["train"], algorithm, profile))


def _train_runtime(method):
    """Minutes allowed for one run (the cluster's time limit): generous for the default
    profiles, whose SA runs take about 6 minutes and MA runs 1-3 minutes (docs/dqn.md)."""
    return 30 if trained_method(method)[0] == "sa_dqn" else 20


def _train_priority(method):
    """Longest jobs first (LPT: a short last job leaves less of the cores idle at the end):
    the SA runs (about 6 minutes each), then the MA runs by fleet size (1-3 minutes).
    Jobs without a priority (rollouts, baselines, tables) fill the cores in between."""
    if trained_method(method)[0] == "sa_dqn":
        return 50
    return lambda wc: parse_case(bare_case(wc)).N


# A training rule for each trained method (ma_dqn, sa_dqn with train.profile; their *_paper versions
# (the study's recipe, profile paper, seeds train.paper_seeds).
for _method in TRAINED_METHODS:

    rule:
        name:
            f"train_{_method}"
        input:
            instance="results/instances/{case}.json",
            placement="results/plans/opt/{case}.csv",
        output:
            model=f"results/train/{_method}/seed{{seed}}/{{case}}/model.zip",
            qnet=f"results/train/{_method}/seed{{seed}}/{{case}}/q_network.npz",
            curve=f"results/train/{_method}/seed{{seed}}/{{case}}/curve.csv",
            evals=f"results/train/{_method}/seed{{seed}}/{{case}}/evaluations.csv",
            hyper=f"results/train/{_method}/seed{{seed}}/{{case}}/hyperparameters.json",
            plan=f"results/plans/{_method}/seed{{seed}}/{{case}}.csv",
            row=f"results/rows/{_method}/seed{{seed}}/{{case}}.csv",
        log:
            f"results/logs/train_{_method}/seed{{seed}}/{{case}}.log",
        benchmark:
            f"results/benchmarks/train_{_method}/seed{{seed}}/{{case}}.tsv"
        params:
            method=_method,
            algorithm=trained_method(_method)[0],
            profile=trained_method(_method, config["train"])[1],
            case=bare_case,
            seed=lambda wc: int(wc.seed),
            hyper=_train_hyper(_method),
            sa_max_actions=config["train"]["sa_max_actions"],
            code=code_param(SCRIPTS / "train_agent.py"),
        priority: _train_priority(_method)
        threads: 1  # numpy only (the network from q_network.npz)
        resources:
            mem_mb=3000,
            runtime=_train_runtime(_method),
        conda:
            "../envs/deepdispatch.yaml"
        script:
            "../scripts/train_agent.py"


# Rollout plans (train.rollout): the greedy policy of each trained network is the base
# policy of a fortified rollout from the same placement; reported as {method}_rollout.
# Library: deepdispatch.agents.rollout; script: workflow/scripts/rollout_agent.py
for _method in HYPER_CLASSES:

    rule:
        name:
            f"rollout_{_method}"
        input:
            instance="results/instances/{case}.json",
            qnet=f"results/train/{_method}/seed{{seed}}/{{case}}/q_network.npz",
            hyper=f"results/train/{_method}/seed{{seed}}/{{case}}/hyperparameters.json",
        output:
            plan=f"results/plans/{_method}_rollout/seed{{seed}}/{{case}}.csv",
            row=f"results/rows/{_method}_rollout/seed{{seed}}/{{case}}.csv",
        log:
            f"results/logs/rollout_{_method}/seed{{seed}}/{{case}}.log",
        benchmark:
            f"results/benchmarks/rollout_{_method}/seed{{seed}}/{{case}}.tsv"
        params:
            method=f"{_method}_rollout",
            case=bare_case,
            seed=lambda wc: int(wc.seed),
            passes=config["train"]["rollout"]["passes"],
            beam=config["train"]["rollout"]["beam"],
            local_search_evals=config["train"]["rollout"]["local_search_evals"],
            local_search_kick=config["train"]["rollout"]["local_search_kick"],
            code=code_param(SCRIPTS / "rollout_agent.py"),
        threads: config["train"]["threads"]
        resources:
            mem_mb=2000,
            runtime=10,
        conda:
            "../envs/deepdispatch.yaml"
        script:
            "../scripts/rollout_agent.py"
