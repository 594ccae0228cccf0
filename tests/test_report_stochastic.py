"""The stochastic stage's report page and README block: the statements of
deepdispatch.report.stochastic_stats and deepdispatch.report.stochastic_page on small
synthetic per-day rows with exact numbers, the rule's script, its captions and the README
writer's ``stochastic`` block."""

from __future__ import annotations

import re
import runpy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from deepdispatch.report import stochastic_page as P
from deepdispatch.report import stochastic_stats as S
from deepdispatch.report.learning import learning_frame, training_frame
from deepdispatch.report.render import DASH
from deepdispatch.report.rst import rst_to_html
from deepdispatch.stochastic.summary import check_rows, summary_frame, sweep_frame
from tests.conftest import Named
from tests.test_report import check_rst

REPO = Path(__file__).resolve().parents[1]
# case -> (M, N, block, scale of its hindsight profits)
CASES = {
    "M3_N5_HDB": (3, 5, "HDB", 1.0),
    "M3_N10_MDB": (3, 10, "MDB", 2.0),
    "M4_N5_LDB": (4, 5, "LDB", 3.0),
}
HINDSIGHT = np.array([1000.0, 1100.0, 1200.0, 1300.0])  # per day, x the case's scale; mean 1150
# method -> (fraction of the day's hindsight profit (one per seed), online seconds per day,
# longest step in seconds); 6 steps a day. greedy is 2% below mpc on every day.
METHODS = {
    "hindsight": ([1.0], 0.06, 0.06),
    "opt_plan": ([0.90], 0.0, 0.0),
    "mpc": ([0.95], 0.6, 0.25),
    "greedy": ([0.95 * 0.98], 0.006, 0.002),
    "ma_dqn_stoch": ([0.96, 0.98], 0.012, 0.004),  # two seeds: 0.97 of hindsight per day
}
SEEDED = {"ma_dqn_stoch", "mpc_saa"}


def rows(methods=None, cases=None, demand=None):
    """Per-day rows as results/tables/stochastic.csv holds them; ``methods`` overrides
    METHODS (a fraction per seed may be a dict case -> fractions)."""
    spec = methods or METHODS
    out = []
    for case, (M, N, block, scale) in CASES.items():
        if cases is not None and case not in cases:
            continue
        for method, (fracs, secs, step) in spec.items():
            fr = fracs.get(case) if isinstance(fracs, dict) else fracs
            if fr is None:
                continue
            for seed, frac in enumerate(fr):
                for s, h in enumerate(HINDSIGHT * scale):
                    out.append(
                        {
                            "case": case,
                            "M": M,
                            "N": N,
                            "block": block,
                            "method": method,
                            "seed": seed if method in SEEDED else pd.NA,
                            "scenario": s,
                            "profit": h * frac,
                            "online_seconds": secs,
                            "status": "optimal" if method == "hindsight" else "ok",
                            "max_step_seconds": step,
                            "steps": 6,
                        }
                    )
    df = pd.DataFrame(out)
    df["seed"] = df["seed"].astype("Int64")
    if demand is not None:
        df["demand"] = demand
    return df


def summary_of(methods=None, cases=None) -> pd.DataFrame:
    df = rows(methods, cases)
    check_rows(df)
    return summary_frame(df)


def strict_rst(rst: str) -> None:
    """docutils renders it without a warning, an error or even an info message."""
    from docutils import nodes
    from docutils.core import publish_doctree

    check_rst(rst)
    assert 'class="system-message"' not in rst_to_html(rst)
    doctree = publish_doctree(
        rst, settings_overrides={"report_level": 1, "halt_level": 5, "warning_stream": False}
    )
    assert not list(doctree.findall(nodes.system_message))


def unescape(rst: str) -> str:
    return rst.replace("\\_", "_")


def list_table(rst: str, section: str) -> list[list[str]]:
    """The rows (header first) of the first list-table of the section titled ``section``."""
    lines = rst.split(f"\n{section}\n{'-' * len(section)}\n", 1)[1].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(".. list-table::"))
    table: list[list[str]] = []
    for line in lines[start + 1 :]:
        if line.startswith("   * -"):
            table.append([line[6:].strip()])
        elif line.startswith("     -"):
            table[-1].append(line[6:].strip())
        elif line and not line.startswith("   "):
            break
    return table


@pytest.fixture(scope="module")
def summary():
    return summary_of()


@pytest.fixture(scope="module")
def sweep():
    """The sweep on M3_N5_HDB: the main run (Poisson) and NB k = 2, where every online
    method loses twice as much of hindsight."""
    poisson = rows(cases=["M3_N5_HDB"], demand="poisson")
    worse = {m: ([1 - 2 * (1 - f) for f in fr], s, t) for m, (fr, s, t) in METHODS.items()}
    nb = rows(worse, cases=["M3_N5_HDB"], demand="nb_k2")
    return sweep_frame(pd.concat([poisson, nb], ignore_index=True), ["M3_N5_HDB"])


# --- the numbers ---------------------------------------------------------------------------------
def test_method_stats_exact_values(summary):
    st = S.method_stats(summary).set_index("method")
    # the registry's order
    assert list(st.index) == ["hindsight", "opt_plan", "mpc", "ma_dqn_stoch", "greedy"]
    assert (st["cases"] == 3).all() and (st["days"] == 4).all()
    assert st.loc["ma_dqn_stoch", "seeds"] == 2 and st.loc["mpc", "seeds"] == 0
    assert st.loc["greedy", "pct_mean"] == pytest.approx(93.1)
    assert st.loc["ma_dqn_stoch", "pct_mean"] == pytest.approx(97.0)
    # greedy - mpc = -0.019 x hindsight: -21.85, -43.70, -65.55 $/day on the three cases
    assert st.loc["greedy", "diff_mean"] == pytest.approx(-0.019 * 1150 * 2)
    assert (st.loc["greedy", "above"], st.loc["greedy", "below"], st.loc["greedy", "contains"]) == (
        0,
        3,
        0,
    )
    assert (st.loc["ma_dqn_stoch", "above"], st.loc["ma_dqn_stoch", "below"]) == (3, 0)
    assert st.loc["mpc", "contains"] == 3  # 0 +- 0 against itself
    assert (
        st.loc["mpc", "seconds_mean"] == pytest.approx(0.1) and st.loc["mpc", "seconds_max"] == 0.25
    )
    # without the `all` rows the same numbers, recomputed over the cases
    again = S.method_stats(summary[summary["case"] != "all"]).set_index("method")
    pd.testing.assert_frame_equal(again, st)


def test_precision_stats_and_the_days_a_case_needs():
    """Greedy's daily share alternates 0.95 x 0.98 x (1, 0.9): its 95% half-width is
    t(0.975, 3) x sd / 2 on every case, beyond 1 point, and ±1 needs ceil(4 (hw / 1)^2)
    days; the other methods earn a fixed share (half-width 0, within on every case)."""
    from scipy import stats

    df = rows()
    g = df["method"] == "greedy"
    df.loc[g, "profit"] *= np.tile([1.0, 0.9, 1.0, 0.9], int(g.sum()) // 4)
    summary = summary_frame(df)
    p = S.precision_stats(summary).set_index("method")
    # hindsight has no interval
    assert list(p.index) == ["opt_plan", "mpc", "ma_dqn_stoch", "greedy"]
    pct = 100 * 0.95 * 0.98 * np.array([1.0, 0.9, 1.0, 0.9])
    half = stats.t.ppf(0.975, 3) * pct.std(ddof=1) / 2
    assert p.loc["greedy", "half_max"] == pytest.approx(half, rel=1e-9)
    assert (p.loc["greedy", "within"], p.loc["greedy", "cases"], p.loc["greedy", "days"]) \
        == (0, 3, 4)
    assert p.loc["greedy", "days_needed"] == int(np.ceil(4 * half**2)) == 293
    assert (p.loc["mpc", "within"], p.loc["mpc", "days_needed"]) == (3, 4)
    notes = P.stochastic_notes(summary)
    strict_rst(notes)
    assert ("1 method (Greedy) is not within it on every case; the largest number of days "
            "needed is 293.") in notes
    table = list_table(notes, "Precision: test days for \u00b11.0 point")
    assert table[4] == ["Greedy", "0 of 3", f"{half:.2f}", p.loc["greedy", "case_max"], "4", "293"]
    assert "Every method is within it on every case." in P.stochastic_notes(summary_of())


def test_targets_hold_when_ma_dqn_stoch_beats_both(summary):
    v = S.target_verdicts(summary)
    assert v["plan"]["verdict"] == "holds" and v["mpc"]["verdict"] == "holds"
    # margins over opt_plan: 0.07 x 1150 x (1, 2, 3) = 80.50, 161.00, 241.50 $/day
    assert v["plan"]["text"] == (
        "MA-DQN (stochastic) ahead of OPT plan on every case: holds. Its mean profit is above OPT "
        "plan's on "
        "all 3 cases; mean margin +161.00 $/day, smallest +80.50 $/day (M3_N5_HDB)."
    )
    assert v["mpc"]["text"].startswith(
        "MA-DQN (stochastic) ahead of MPC on average: holds. Mean paired difference to MPC over "
        "its 3 cases: "
        "+46.00 $/day; its 95% interval lies above zero on 3, below zero on 0 and contains zero on "
        "0."
    )
    assert "97.00% against MPC's 95.00%" in v["mpc"]["text"]


def test_targets_fail_where_ma_dqn_stoch_is_behind():
    # below opt_plan on M3_N10_MDB (0.85 of hindsight), 0.97 elsewhere: behind mpc on average
    methods = dict(
        METHODS,
        ma_dqn_stoch=(
            {"M3_N5_HDB": [0.97], "M3_N10_MDB": [0.85], "M4_N5_LDB": [0.97]},
            0.012,
            0.004,
        ),
    )
    v = S.target_verdicts(summary_of(methods))
    assert v["plan"]["verdict"] == "does not hold" and v["mpc"]["verdict"] == "does not hold"
    assert v["plan"]["text"].startswith(
        "MA-DQN (stochastic) ahead of OPT plan on every case: does not hold. Its mean profit is "
        "above OPT "
        "plan's on 2 of 3 cases and not on 1: M3_N10_MDB (-115.00 $/day)"
    )
    # (23.00 - 230.00 + 69.00) / 3
    assert "over its 3 cases: -46.00 $/day" in v["mpc"]["text"]
    # ahead of opt_plan everywhere, behind mpc: one holds, the other does not
    methods = dict(METHODS, ma_dqn_stoch=([0.93], 0.012, 0.004))
    v = S.target_verdicts(summary_of(methods))
    assert v["plan"]["verdict"] == "holds" and v["mpc"]["verdict"] == "does not hold"


def test_targets_cannot_be_judged_without_the_methods():
    no_target = {m: s for m, s in METHODS.items() if m != "ma_dqn_stoch"}
    v = S.target_verdicts(summary_of(no_target))
    assert {x["verdict"] for x in v.values()} == {"cannot be judged"}
    assert v["mpc"]["text"] == (
        "MA-DQN (stochastic) ahead of MPC on average: cannot be judged; the summary has "
        "no rows of MA-DQN (stochastic)."
    )
    no_mpc = {m: s for m, s in METHODS.items() if m not in ("mpc", "greedy")}
    summary = summary_of(no_mpc)
    assert not any(c.startswith("diff_mpc") for c in summary.columns)
    v = S.target_verdicts(summary)
    assert v["plan"]["verdict"] == "holds"
    assert v["mpc"]["verdict"] == "cannot be judged" and "no rows of MPC" in v["mpc"]["text"]
    rst = P.stochastic_notes(summary)
    strict_rst(rst)
    assert "ahead of MPC on average: cannot be judged" in rst
    assert "The summary has no MPC rows: no paired differences to MPC." in rst


# --- the page ------------------------------------------------------------------------------------
def test_notes_render_and_state_the_numbers(summary, sweep):
    rst = P.stochastic_notes(summary, sweep)
    strict_rst(rst)
    assert rst.startswith("Uncertain demand: online dispatch on sampled days\n")
    text = unescape(rst)
    assert (
        "3 cases, 4 sampled test days per case; 5 methods (Hindsight, OPT plan, MPC, "
        "MA-DQN (stochastic), Greedy)" in text
    )
    assert "mean over cases of these per-case means of ratios" in text
    assert (
        "- Greedy: 93.10% of hindsight on average over 3 cases (the same on every case); mean "
        "paired "
        "difference to MPC -43.70 $/day, its 95% interval above zero on 0 case(s), below zero on 3 "
        "and "
        "containing zero on 0."
    ) in text
    assert (
        "- MPC: 95.00% of hindsight on average over 3 cases (the same on every case); the reference"
        in text
    )
    assert (
        "Among the online methods (all but hindsight) that ran on all 3 cases, MA-DQN (stochastic) "
        "comes "
        "closest to hindsight: 97.00% on average (a regret of 3.00 points). Next: MPC, 95.00% "
        "(2.00 points "
        "behind)."
    ) in text
    assert "- MA-DQN (stochastic) ahead of OPT plan on every case: holds." in text
    assert "- MA-DQN (stochastic) ahead of MPC on average: holds." in text
    times = list_table(rst, "Decision time per step")
    assert times[0] == ["method", "cases", "mean (ms)", "max (ms)"]
    assert ["MPC", "3", "100.000", "250.000"] in times and [
        "OPT plan",
        "3",
        "0.000",
        "0.000",
    ] in times
    blocks = list_table(rst, "% of hindsight by demand block")
    assert blocks[0] == [
        "block",
        "cases",
        "Hindsight",
        "OPT plan",
        "MPC",
        "MA-DQN (stochastic)",
        "Greedy",
    ]
    assert [r[0] for r in blocks[1:]] == ["HDB", "MDB", "LDB"]
    assert blocks[1][2:] == ["100.00", "90.00", "95.00", "97.00", "93.10"]
    by_n = list_table(rst, "% of hindsight by fleet size N")
    assert [r[:2] for r in by_n[1:]] == [["5", "2"], ["10", "1"]]
    # the sweep: regret doubles under NB k = 2
    sw = list_table(rst, "Regret under more dispersed demand (the sweep)")
    assert sw[0] == ["method", "Poisson", "NB k = 2"]
    assert ["MPC", "5.00", "10.00"] in sw and ["OPT plan", "10.00", "20.00"] in sw
    assert not any(r[0] == "Hindsight" for r in sw)
    assert "- MPC: 5.00 points under Poisson, 10.00 under NB k = 2 (+5.00)." in text
    assert "sweep's 1 case (M3_N5_HDB)" in text


def test_notes_methods_on_fewer_cases_and_partial_groups():
    # mpc_saa on one case only (0.96 of hindsight); no ma_dqn_stoch
    methods = {m: s for m, s in METHODS.items() if m != "ma_dqn_stoch"}
    methods["mpc_saa"] = ({"M3_N5_HDB": [0.96]}, 1.2, 0.5)
    rst = P.stochastic_notes(summary_of(methods))
    strict_rst(rst)
    text = unescape(rst)
    assert "MPC comes closest to hindsight: 95.00%" in text
    assert (
        "MPC-SAA ran on 1 of the 3 cases only; on them it reaches 96.00% of hindsight against "
        "95.00% for MPC, "
        "ahead of it."
    ) in text
    assert "- MPC-SAA: 96.00% of hindsight on average over 1 case;" in text
    by_n = list_table(rst, "% of hindsight by fleet size N")
    col = by_n[0].index("MPC-SAA")  # the stage's order: after MPC, before Greedy
    assert (
        by_n[0][col + 1] == "Greedy" and by_n[1][col] == "96.00 (1 of 2)" and by_n[2][col] == DASH
    )
    assert "ahead of OPT plan on every case: cannot be judged" in text


def test_notes_edge_cases_render():
    strict_rst(P.stochastic_notes(summary_frame(rows())[:0]))
    empty_sweep = pd.DataFrame(
        columns=["case", "M", "N", "block", "method", "demand", "dispersion"]
    )
    rst = P.stochastic_notes(summary_of(), empty_sweep)
    strict_rst(rst)
    assert "No dispersion sweep was configured" in rst
    assert "Regret under more dispersed demand" not in P.stochastic_notes(
        summary_of()
    )  # no sweep given
    # a single day per case: no intervals, said so
    one_day = rows()
    one_day = one_day[one_day["scenario"] == 0]
    rst = P.stochastic_notes(summary_frame(one_day))
    strict_rst(rst)
    assert "(no interval, a single day, on 3)" in rst


def test_read_summary_names_the_file_and_column(tmp_path):
    path = tmp_path / "stochastic_summary.csv"
    summary_of().drop(columns=["days"]).to_csv(path, index=False)
    with pytest.raises(ValueError, match=r"stochastic_summary\.csv lacks column\(s\) \['days'\]"):
        S.read_summary(path)
    sweep = tmp_path / "stochastic_sweep.csv"
    pd.DataFrame({"case": ["M3_N5_HDB"], "method": ["mpc"]}).to_csv(sweep, index=False)
    with pytest.raises(
        ValueError,
        match=r"stochastic_sweep\.csv lacks column\(s\) \['demand', 'pct_hindsight_mean'\]",
    ):
        S.read_sweep(sweep)


# --- the README block ----------------------------------------------------------------------------
def test_readme_block_rows(summary):
    block = P.stochastic_readme_markdown(summary, days=4)
    lines = block.splitlines()
    assert lines[0] == (
        "Results of `snakemake --cores 2 stochastic` (generated by "
        "`scripts/update_readme_status.py`; do not edit by hand)."
    )
    assert lines[2].startswith(
        "Online dispatch on 3 cases, 4 sampled test days per case, Poisson demand around "
        "each instance's mean demand;"
    )
    assert "another run" not in block
    assert lines[4] == (
        "| method | cases | mean % of hindsight [min, max over cases] | mean difference to MPC "
        "($/day) | cases ahead of / behind MPC (95% CI) | mean decision time per step (ms) |"
    )
    assert "| Greedy | 3 | 93.10 [93.10, 93.10] | -43.70 | 0 / 3 | 1.000 |" in lines
    assert "| MPC | 3 | 95.00 [95.00, 95.00] | 0 (reference) | \u2013 | 100.000 |" in lines
    assert "| MA-DQN (stochastic) | 3 | 97.00 [97.00, 97.00] | +46.00 | 3 / 0 | 2.000 |" in lines
    assert "| OPT plan | 3 | 90.00 [90.00, 90.00] | -115.00 | 0 / 3 | 0.000 |" in lines
    # the configured demand and days in the sentence
    other = P.stochastic_readme_markdown(
        summary,
        days=100,
        demand={"distribution": "negative_binomial", "dispersion": 2.0, "sigma": 0.1},
    )
    assert (
        "negative binomial demand (dispersion k = 2) with a lognormal shock per day (sd of its log "
        "0.1)" in other
    )
    assert (
        "The configuration asks for at least 100 test days per case: "
        "this summary is of another run."
        in other
    )
    # Stein's rule only adds days: a summary with more days than the pilot's is this run's
    assert "another run" not in P.stochastic_readme_markdown(summary, days=2)


def test_readme_block_ranges_differ_between_cases():
    methods = dict(
        METHODS,
        greedy=({"M3_N5_HDB": [0.90], "M3_N10_MDB": [0.93], "M4_N5_LDB": [0.80]}, 0.006, 0.002),
    )
    block = P.stochastic_readme_markdown(summary_of(methods))
    row = next(line for line in block.splitlines() if line.startswith("| Greedy |"))
    assert row.split(" | ")[2] == "87.67 [80.00, 93.00]"


# --- the rule's script and captions --------------------------------------------------------------
@pytest.mark.parametrize("with_sweep", [True, False])
def test_report_stochastic_script_writes_both_outputs(tmp_path, summary, sweep, with_sweep):
    summary.to_csv(tmp_path / "stochastic_summary.csv", index=False)  # as Table.to_csv writes it
    sweep.to_csv(tmp_path / "stochastic_sweep.csv", index=False)
    table = rows()
    table.to_csv(tmp_path / "stochastic.csv", index=False)
    record = tmp_path / "hyperparameters.json"
    record.write_text('{"train_seconds": 12.5}')
    out = {
        "notes": tmp_path / "out" / "stochastic_notes.rst",
        "notes_html": tmp_path / "out" / "stochastic_notes.html",
        "readme": tmp_path / "out" / "readme_block.md",
    }
    out["notes"].parent.mkdir()
    sm = Named(
        input=Named(
            summary=str(tmp_path / "stochastic_summary.csv"),
            table=str(tmp_path / "stochastic.csv"),
            sweep=[str(tmp_path / "stochastic_sweep.csv")] if with_sweep else [],
            training=[str(record)],
        ),
        output=Named({k: str(v) for k, v in out.items()}),
        params=Named(days=4, demand={"distribution": "poisson", "dispersion": None, "sigma": 0.0},
                     training=[["ma_dqn", 0, "M3_N5_HDB"]]),
        log=[str(tmp_path / "report_stochastic.log")],
    )
    runpy.run_path(
        str(REPO / "workflow/scripts/report_stochastic.py"), init_globals={"snakemake": sm}
    )
    rst = out["notes"].read_text()
    strict_rst(rst)
    # read back from CSV, the same statements as from the frame
    learning = learning_frame(table, training_frame([("ma_dqn", 0, "M3_N5_HDB", record)]))
    assert rst == P.stochastic_notes(summary, sweep if with_sweep else None, learning)
    assert "Does learning beat re-optimisation?" in rst
    assert ("Regret under more dispersed demand" in rst) == with_sweep
    html = out["notes_html"].read_text()
    assert html.lstrip().lower().startswith("<!doctype html") and "<table" in html
    assert out["readme"].read_text() == P.stochastic_readme_markdown(summary, days=4)
    log = (tmp_path / "report_stochastic.log").read_text()
    assert "ahead of MPC on average: holds" in log


def test_stochastic_rules_captions_exist_and_render():
    from docutils.core import publish_parts

    smk = (REPO / "workflow/rules/stochastic.smk").read_text()
    assert "\ndef " not in smk  # helpers live in workflow/rules/helpers/
    names = set(re.findall(r'caption\("([a-z0-9_]+)"\)', smk))
    names |= set(
        re.findall(r'"(stochastic_[a-z_]+)"', smk.split("STOCH_FIGURES = ", 1)[1].splitlines()[0])
    )
    assert {
        "stochastic_notes",
        "stochastic_pct_hindsight",
        "stochastic_compute",
        "stochastic_sweep",
    } <= names
    for name in names:
        path = REPO / "workflow/report" / f"{name}.rst"
        assert path.exists(), f"missing caption {path}"
        parts = publish_parts(path.read_text(), writer="html", settings_overrides={"halt_level": 2})
        assert parts["body"].strip()
    rule = smk.split("rule report_stochastic:", 1)[1]
    assert "category=STOCH_CATEGORY" in rule and 'STOCH_CATEGORY = "7 Uncertain demand"' in smk
    assert (
        "rules.report_stochastic.output"
        in (REPO / "Snakefile").read_text().split("rule stochastic:", 1)[1]
    )


# --- update_readme_status.py --only stochastic ---------------------------------------------------
STATUS = "<!-- status:start -->\nkept\n<!-- status:end -->\n"
BLOCK = "<!-- stochastic:start -->\nold\n<!-- stochastic:end -->\n"


def _update(tables: Path, readme: Path, *args: str) -> subprocess.CompletedProcess:
    cmd = [
        sys.executable,
        str(REPO / "scripts/update_readme_status.py"),
        "--results",
        str(tables),
        "--readme",
        str(readme),
        *args,
    ]
    return subprocess.run(cmd, capture_output=True, text=True)


def test_update_readme_only_stochastic(tmp_path, summary):
    tables, readme = tmp_path / "tables", tmp_path / "README.md"
    tables.mkdir()
    text = f"x\n{STATUS}{BLOCK}y\n"
    readme.write_text(text)
    res = _update(tables, readme, "--only", "stochastic")
    assert res.returncode == 1 and "stochastic_readme_block.md does not exist" in res.stderr
    assert "snakemake --cores 2 stochastic" in res.stderr
    block = P.stochastic_readme_markdown(summary)
    (tables / "stochastic_readme_block.md").write_text(block)
    assert _update(tables, readme, "--only", "stochastic", "--check").returncode == 1
    res = _update(tables, readme, "--only", "stochastic")
    assert res.returncode == 0, res.stderr
    assert readme.read_text() == text.replace("old\n", block)  # the status block untouched
    assert _update(tables, readme, "--only", "stochastic", "--check").returncode == 0


def test_update_readme_only_stochastic_without_markers(tmp_path):
    tables, readme = tmp_path / "tables", tmp_path / "README.md"
    tables.mkdir()
    (tables / "stochastic_readme_block.md").write_text("| method |\n")
    text = f"x\n{STATUS}"
    readme.write_text(text)
    res = _update(tables, readme, "--only", "stochastic")
    assert res.returncode == 1
    assert (
        "<!-- stochastic:start --> ... <!-- stochastic:end -->" in res.stderr
        and "Traceback" not in res.stderr
    )
    assert readme.read_text() == text
    # a full update skips the block it has no markers for, and says so
    (tables / "readme_status.md").write_text("new status\n")
    res = _update(tables, readme)
    assert res.returncode == 0, res.stderr
    assert "no markers <!-- stochastic:start -->" in res.stderr
    assert readme.read_text() == "x\n<!-- status:start -->\nnew status\n<!-- status:end -->\n"
