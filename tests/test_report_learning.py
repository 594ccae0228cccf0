"""The report's section on whether learning beats re-optimisation: every number from the
per-day rows and the training records, exact on a small table."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from deepdispatch import registry
from deepdispatch.report.learning import learning_frame, training_frame
from deepdispatch.report.stochastic_page import LEARNING_TITLE as TITLE
from deepdispatch.report.stochastic_page import learning_section, stochastic_notes
from deepdispatch.stochastic.summary import summary_frame

PROFITS = {  # case -> method -> profit per day (3 days)
    "M3_N5_HDB": {"hindsight": [100, 100, 100], "mpc": [90, 92, 94], "mpc_saa": [95, 95, 95],
                  "mpc_tuned": [96, 97, 98], "ma_dagger": [80, 81, 82]},
    "M4_N10_MDB": {"hindsight": [200, 200, 200], "mpc": [190, 190, 190],
                   "mpc_tuned": [190, 190, 190], "ma_dagger": [150, 160, 170]},
}


def _table() -> pd.DataFrame:
    rows = []
    for case, methods in PROFITS.items():
        M, N = int(case[1]), int(case.split("_")[1][1:])
        for m, profits in methods.items():
            for s, p in enumerate(profits):
                rows.append({"case": case, "M": M, "N": N, "block": case[-3:], "method": m,
                             "seed": 0 if registry.seeded(m) else None, "scenario": s,
                             "profit": float(p), "online_seconds": 0.06, "status": "ok",
                             "max_step_seconds": 0.02, "steps": 6, "demand": "poisson"})
    return pd.DataFrame(rows)


def test_the_frame_pairs_each_learner_with_mpc_and_mpc_saa(tmp_path):
    records = []
    for i, (m, case, secs) in enumerate([("mpc_tuned", "M3_N5_HDB", 30.0),
                                         ("mpc_tuned", "M4_N10_MDB", 40.0),
                                         ("ma_dagger", "M3_N5_HDB", 50.0)]):
        f = tmp_path / f"{i}.json"
        f.write_text(json.dumps({"method": m, "train_seconds": secs}))
        records.append((m, 0, case, f))
    frame = learning_frame(_table(), training_frame(records)).set_index("method")
    assert list(frame.index) == ["mpc", "mpc_saa", "mpc_tuned", "ma_dagger"]
    tuned = frame.loc["mpc_tuned"]
    # M3_N5_HDB: +6, +5, +4 over mpc (ahead: the interval is above 0); M4_N10_MDB: 0 every day
    assert tuned["vs_mpc"] == pytest.approx((5.0 + 0.0) / 2)
    assert (tuned["above_mpc"], tuned["below_mpc"], tuned["cases"]) == (1, 0, 2)
    assert tuned["saa_cases"] == 1 and tuned["vs_saa"] == pytest.approx(2.0)
    assert tuned["pct_mean"] == pytest.approx((97.0 + 95.0) / 2)
    assert tuned["train_seconds"] == pytest.approx(35.0) and tuned["step_ms"] == pytest.approx(10.0)
    dagger = frame.loc["ma_dagger"]
    assert dagger["vs_mpc"] == pytest.approx((-11.0 - 30.0) / 2) and dagger["below_mpc"] == 2
    assert dagger["train_seconds"] == pytest.approx(50.0)
    assert np.isnan(frame.loc["mpc", "train_seconds"]) and frame.loc["mpc", "vs_mpc"] == 0.0


def test_the_section_says_who_is_ahead_and_keeps_the_losers():
    text = "\n".join(learning_section(learning_frame(_table())))
    assert text.lstrip().startswith(TITLE)
    assert "MPC, learned forecast: 96.00% of hindsight on 2 case(s), +2.50 $/day against MPC" \
        in text
    assert "DAgger (hindsight)" in text and "behind on 2" in text
    assert "Ahead of MPC on average and on more cases than behind: MPC, learned forecast." in text
    assert learning_section(
        learning_frame(_table()[lambda d: d.method.isin(["hindsight", "greedy"])])) == []


def test_the_stage_s_page_holds_the_section():
    table = _table()
    notes = stochastic_notes(summary_frame(table), None, learning_frame(table))
    assert TITLE in notes and notes.index(TITLE) < notes.index("Decision time per step")
    assert TITLE not in stochastic_notes(summary_frame(table))


def test_a_record_without_its_seconds_is_named(tmp_path):
    f = tmp_path / "hyperparameters.json"
    f.write_text("{}")
    with pytest.raises(ValueError, match="hyperparameters.json: key 'train_seconds' missing"):
        training_frame([("mpc_tuned", 0, "M3_N5_HDB", f)])


def test_the_sweep_table_gives_each_learner_s_lead_per_demand_model():
    from deepdispatch.report.learning import learning_sweep_frame
    from deepdispatch.stochastic.summary import sweep_frame

    table = _table()
    nb = table.assign(demand="nb_k2_sigma0.0")
    # under NB k = 2 MPC-SAA earns 99 a day on M3_N5_HDB: mpc_tuned (96, 97, 98) falls behind it
    nb.loc[nb["method"].eq("mpc_saa"), "profit"] = 99.0
    sweep = sweep_frame(pd.concat([table, nb], ignore_index=True), ["M3_N5_HDB", "M4_N10_MDB"])
    frame = learning_sweep_frame(sweep)
    assert list(frame["demand"].unique()) == ["poisson", "nb_k2_sigma0.0"]  # least dispersed first
    tuned = frame[frame["method"] == "mpc_tuned"].set_index("demand")
    # % of hindsight: M3_N5_HDB 97 (mpc 92, mpc_saa 95 / 99), M4_N10_MDB 95 (mpc 95)
    assert tuned.loc["poisson", "vs_mpc_points"] == pytest.approx((5.0 + 0.0) / 2)
    assert tuned.loc["poisson", "vs_saa_points"] == pytest.approx(2.0)
    assert tuned.loc["nb_k2_sigma0.0", "vs_saa_points"] == pytest.approx(-2.0)
    assert tuned.loc["poisson", "cases"] == 2 \
        and tuned.loc["poisson", "pct_mean"] == pytest.approx(96.0)
    text = "\n".join(learning_section(learning_frame(table), frame))
    assert "Under more dispersed demand (the dispersion sweep, 2 case(s))" in text
    assert "+2.50 / +2.00" in text and "+2.50 / -2.00" in text
    assert "Ahead of MPC-SAA under every demand model of the sweep: none of them." in text
    assert learning_sweep_frame(None).empty
    notes = stochastic_notes(summary_frame(table), sweep, learning_frame(table))
    assert "Under more dispersed demand" in notes
