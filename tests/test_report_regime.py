"""Report pieces of the study regime: gaps on both instance sets, the fit's
tables, figures and notes, and the report script, on small synthetic frames."""

from __future__ import annotations

import json
import re
import runpy
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from deepdispatch.evaluate import StudyFigures
from deepdispatch.report import regime_figures as RF
from deepdispatch.report import regime_frames as RD
from deepdispatch.report import regime_page as RP
from deepdispatch.report import regime_tables as RT
from deepdispatch.report.render import DASH, PM
from deepdispatch.report.rst import rst_to_html
from tests.conftest import Named
from tests.test_inputs_regime import AIRCRAFT, ECON, SUPPLIERS
from tests.test_inputs_regime import _tables as regime_tables
from tests.test_report import check_html, check_latex, check_markdown, check_rst

REPO = Path(__file__).resolve().parents[1]
COLS = [
    "case",
    "M",
    "N",
    "block",
    "method",
    "seed",
    "profit",
    "train_seconds",
    "solve_seconds",
    "status",
]
CASES = {"M3_N5_HDB": (3, 5, "HDB"), "M3_N10_HDB": (3, 10, "HDB"), "M3_N5_MDB": (3, 5, "MDB")}


def rows(spec):
    """Profit rows from (case, method, seed, profit)."""
    out = []
    for case, method, seed, profit in spec:
        M, N, block = CASES[case]
        out.append(
            [
                case,
                M,
                N,
                block,
                method,
                seed,
                float(profit),
                np.nan,
                1.0,
                "optimal" if method == "opt" else "ok",
            ]
        )
    return pd.DataFrame(out, columns=COLS)


@pytest.fixture(scope="module")
def default():
    return rows(
        [
            ("M3_N5_HDB", "opt", None, 1000),
            ("M3_N5_HDB", "ma_dqn", 0, 900),
            ("M3_N5_HDB", "ma_dqn", 1, 800),
            ("M3_N5_HDB", "greedy", None, 950),
            ("M3_N10_HDB", "opt", None, 2000),
            ("M3_N10_HDB", "ma_dqn", 0, 1900),
            ("M3_N10_HDB", "ma_dqn", 1, 1900),
            ("M3_N5_MDB", "opt", None, 500),
            ("M3_N5_MDB", "ma_dqn", 0, 450),
            ("M3_N5_MDB", "ma_dqn", 1, 400),
        ]
    )


@pytest.fixture(scope="module")
def implied():
    return rows(
        [
            ("M3_N5_HDB", "opt", None, 4000),
            ("M3_N5_HDB", "ma_dqn", 0, 3960),
            ("M3_N5_HDB", "ma_dqn", 1, 3920),
            ("M3_N5_HDB", "greedy", None, 3800),
            ("M3_N10_HDB", "opt", None, 8000),
            ("M3_N10_HDB", "ma_dqn", 0, 7200),
            ("M3_N10_HDB", "ma_dqn", 1, 7600),
            ("M3_N5_MDB", "opt", None, 900),
        ]
    )


@pytest.fixture(scope="module")
def study():
    keys = [(c, *CASES[c]) for c in CASES]
    gaps = pd.DataFrame(
        [
            (c, M, N, b, "ma_dqn", g, 5)
            for (c, M, N, b), g in zip(keys, (2.0, 4.0, 6.0), strict=True)
        ],
        columns=["case", "M", "N", "block", "method", "gap_percent", "table"],
    )
    profits = pd.DataFrame(
        [
            (c, M, N, b, "opt", p, 3)
            for (c, M, N, b), p in zip(keys, (4100, 8100, 880), strict=True)
        ],
        columns=["case", "M", "N", "block", "method", "profit_usd", "table"],
    )
    meta = {
        "citation": {"short": "Study (2023)"},
        "tables": {"gap_ma_dqn": {"number": 5}, "profit_opt": {"number": 3}},
    }
    return StudyFigures(profits=profits, gaps=gaps, meta=meta)


@pytest.fixture(scope="module")
def residuals():
    return pd.DataFrame(
        {
            "case": ["M3_N5_MDB", "M3_N10_HDB", "M3_N5_HDB"],
            "M": [3, 3, 3],
            "N": [5, 10, 5],
            "block": ["MDB", "HDB", "HDB"],
            "study_opt": [880.0, 8100.0, 4100.0],
            "default_opt": [500.0, 2000.0, 1000.0],
            "implied_opt": [900.0, 8000.0, 4090.0],
            "default_rel_error": [-0.431818, -0.753086, -0.756098],
            "implied_rel_error": [0.022727, -0.012346, -0.002439],
            "within_tolerance": [False, False, True],
        }
    )


@pytest.fixture(scope="module")
def fit():
    return {
        "label": "study regime",
        "source": "fit",
        "parameters": {
            "demand": {"HDB": {"base": 3.9, "v4": 1.2}, "MDB": {"base": 1.75, "v4": 0.9}},
            "route_length_factor": 1.05,
            "price_supplier": "pge_ev2a",
            "prices": {"peak": 0.41, "off_peak": 0.18},
        },
        "groups": ["base", "v4"],
        "blocks": ["HDB", "MDB"],
        "base_size": 3,
        "tolerance": 0.01,
        "objective": 0.0012,
        "start_objective": 0.52,
        "within_tolerance": 1,
        "cases": 3,
        "solves": 120,
        "seconds": 33.5,
        "method": "Coordinate descent on *demand* multipliers, then `route_length_factor_` and "
        "prices | minimising the sum of squared relative errors_ of OPT against the study's "
        "Table 3.",
    }


# --- gaps -------------------------------------------------------------------------------------
def test_regime_gaps_exact_values_and_study_order(default, implied, study):
    g = RD.regime_gaps(default, implied, study, "ma_dqn")
    assert list(g["case"]) == ["M3_N5_HDB", "M3_N10_HDB", "M3_N5_MDB"]  # M, block, then N
    assert g["default_gap"].tolist() == pytest.approx([15.0, 5.0, 15.0])
    assert g["default_gap_std"].tolist() == pytest.approx([np.sqrt(50), 0.0, np.sqrt(50)])
    assert g["implied_gap"].iloc[:2].tolist() == pytest.approx([1.5, 7.5])
    assert g["implied_gap_std"].iloc[:2].tolist() == pytest.approx([np.sqrt(0.5), np.sqrt(12.5)])
    assert np.isnan(g["implied_gap"].iloc[2])
    assert g["study_gap"].tolist() == [2.0, 4.0, 6.0]
    assert list(g.columns) == RD.REGIME_GAP_COLUMNS


def test_regime_gap_table_cells_dash_and_mean_row(default, implied, study):
    t = RT.regime_gap_table(default, implied, study, "ma_dqn")
    b = t.body
    assert t.name == "regime_gap_ma_dqn" and "MA-DQN" in t.title
    assert list(b.index) == ["M3_N5_HDB", "M3_N10_HDB", "M3_N5_MDB", "mean"]
    study_col, dflt, impl = b.columns
    assert b.loc["M3_N5_HDB", dflt] == f"15.00{PM}7.07"
    assert b.loc["M3_N10_HDB", dflt] == f"5.00{PM}0.00"
    assert b.loc["M3_N5_HDB", impl] == f"1.50{PM}0.71"
    assert b.loc["M3_N10_HDB", impl] == f"7.50{PM}3.54"
    assert b.loc["M3_N5_MDB", impl] == DASH  # ma_dqn did not run there in the study regime
    assert b.loc["M3_N5_MDB", study_col] == "6.00"
    # mean over the two cases that ran in both sets
    assert b.loc["mean"].tolist() == ["3.00", "10.00", "4.50"]
    assert any("2 case(s)" in n for n in t.notes) and any("Table 5" in n for n in t.notes)
    check_markdown(t.to_markdown())
    check_latex(t.to_latex())
    check_html(t.to_html())


def test_regime_gap_table_single_runs_and_unpublished_method(default, implied, study):
    b = RT.regime_gap_table(default, implied, study, "greedy").body
    assert list(b.index) == ["M3_N5_HDB", "mean"]
    assert b.loc["M3_N5_HDB"].tolist() == [DASH, "5.00", "5.00"]  # no ± for one run
    t = RT.regime_gap_table(default, implied, study, "sa_dqn")  # ran nowhere
    assert list(t.body.index) == ["mean"] and t.body.loc["mean"].tolist() == [DASH] * 3
    check_latex(t.to_latex())


def test_regime_gap_summary_values_and_ci(default, implied, study):
    s = RD.regime_gap_summary(default, implied, study, ["ma_dqn", "greedy"])
    assert list(zip(s["method"], s["regime"], strict=True)) == [
        (m, r) for m in ("ma_dqn", "greedy") for r in ("study", "default", "implied")
    ]
    r = s.set_index(["method", "regime"])
    assert r.loc[("ma_dqn", "default"), "cases"] == 3 and r.loc[("ma_dqn", "default"), "runs"] == 6
    assert r.loc[("ma_dqn", "default"), "gap_percent_mean"] == pytest.approx(35 / 3)
    assert r.loc[("ma_dqn", "implied"), "gap_percent_mean"] == pytest.approx(4.5)
    assert r.loc[("ma_dqn", "implied"), "gap_percent_max"] == pytest.approx(7.5)
    assert r.loc[("ma_dqn", "implied"), "case_max"] == "M3_N10_HDB"
    assert r.loc[("ma_dqn", "study"), "cases"] == 3
    assert r.loc[("ma_dqn", "study"), "gap_percent_mean"] == pytest.approx(4.0)
    for key in [("ma_dqn", "study"), ("ma_dqn", "default"), ("ma_dqn", "implied")]:
        lo, mean, hi = r.loc[key, ["gap_percent_ci_low", "gap_percent_mean", "gap_percent_ci_high"]]
        assert lo <= mean <= hi and lo < hi
    assert r.loc[("greedy", "study"), "cases"] == 0 and np.isnan(
        r.loc[("greedy", "study"), "gap_percent_mean"]
    )
    t = RT.regime_gap_summary_table(s)
    assert t.body.shape == (6, 5)
    assert t.body.iloc[0, 3] == DASH or "\u2013" in t.body.iloc[0, 3]
    assert t.body.loc[("Greedy", "study (published)")].iloc[2] == DASH
    check_markdown(t.to_markdown())
    check_latex(t.to_latex())


# --- the fit ------------------------------------------------------------------------------------
def test_regime_fit_table_counts_and_order(residuals):
    t = RT.regime_fit_table(residuals, tolerance=0.01)
    b = t.body
    assert list(b.index)[:3] == ["M3_N5_HDB", "M3_N10_HDB", "M3_N5_MDB"]
    last = b.iloc[-1]
    assert last.iloc[5] == "1 of 3"
    assert last.iloc[2] == f"{100 * np.mean([0.756098, 0.753086, 0.431818]):.2f}"
    assert last.iloc[4] == f"{100 * np.mean([0.002439, 0.012346, 0.022727]):.2f}"
    assert b.loc["M3_N5_HDB"].tolist() == [
        "4100.00",
        "1000.00",
        "-75.61",
        "4090.00",
        "-0.24",
        "yes",
    ]
    assert b.loc["M3_N5_MDB", b.columns[5]] == "no"
    # a CSV's bools come back as strings or bools: both count
    t2 = RT.regime_fit_table(residuals.assign(within_tolerance=["False", "True", "True"]))
    assert t2.body.iloc[-1, 5] == "2 of 3"
    check_latex(t.to_latex())
    check_markdown(t.to_markdown())


def test_regime_parameters_table(fit):
    t = RT.regime_parameters_table(fit)
    d = t.data
    assert (
        d["kind"].tolist() == ["demand multiplier"] * 4 + ["route length"] + ["implied price"] * 2
    )
    assert d["value"].tolist() == [3.9, 1.2, 1.75, 0.9, 1.05, 0.41, 0.18]
    assert d.loc[d["kind"] == "implied price", "supplier"].tolist() == ["pge_ev2a"] * 2
    assert t.body.index.names == ["kind", "parameter"]
    assert t.body.loc[("implied price", "pge_ev2a, peak"), "value"] == "0.4100"
    assert any("not observed" in n for n in t.notes)
    check_latex(t.to_latex())
    check_html(t.to_html())
    # no price supplier: no price rows
    bare = dict(fit, parameters=dict(fit["parameters"], price_supplier=None, prices={}))
    assert "implied price" not in set(RD.regime_parameters(bare)["kind"])


def test_regime_notes_are_valid_rst(fit, residuals):
    from docutils import nodes
    from docutils.core import publish_doctree

    rst = RP.regime_notes(fit, residuals)
    check_rst(rst)
    page = rst_to_html(rst)
    assert 'class="system-message"' not in page
    doctree = publish_doctree(
        rst, settings_overrides={"report_level": 1, "halt_level": 5, "warning_stream": False}
    )
    assert not list(doctree.findall(nodes.system_message))
    assert rst.startswith("Study regime: parameters implied by the study's results\n")
    assert "implied" in rst and "not observed" in rst
    assert "1 of 3 case(s) are within the tolerance" in rst
    outside = rst.split("Cases outside the tolerance", 1)[1]
    assert (
        "M3\\_N5\\_MDB" in outside
        and "M3\\_N10\\_HDB" in outside
        and "M3\\_N5\\_HDB" not in outside
    )
    assert "Coordinate descent" in rst
    # every case within: still valid, says so
    check_rst(
        RP.regime_notes(
            dict(fit, source="config", method=None), residuals.assign(within_tolerance=True)
        )
    )


# --- figures ------------------------------------------------------------------------------------
def test_regime_profit_figure_panels_and_lines(default, implied, study):
    import matplotlib.pyplot as plt

    fig = RF.regime_profit_figure(default, implied, study)
    assert len(fig.axes) == 2  # M = 3 x (HDB, MDB)
    for ax in fig.axes:
        assert len(ax.get_lines()) == 3
        assert "$" in ax.get_ylabel() or ax.get_ylabel() == ""
    assert "N" in fig.axes[0].get_xlabel()
    assert [a.get_title() for a in fig.axes] == ["M = 3, HDB", "M = 3, MDB"]
    plt.close(fig)
    fig = RF.regime_profit_figure(default, implied, None)  # no study: two series
    assert all(len(ax.get_lines()) == 2 for ax in fig.axes)
    plt.close(fig)


def test_regime_fit_figure(residuals, fit):
    import matplotlib.pyplot as plt

    fig = RF.regime_fit_figure(residuals, fit)
    left, right = fig.axes
    assert len(left.get_lines()) == 3  # zero line, before, after
    assert len(left.patches) == 1  # the tolerance band
    assert len(right.patches) == 4  # 2 blocks x 2 groups
    assert any("1.05" in t.get_text() and "0.4100" in t.get_text() for t in right.texts)
    plt.close(fig)


# --- the script -------------------------------------------------------------------------------
def test_report_study_regime_script_writes_every_output(tmp_path, default, implied, residuals, fit):
    import matplotlib.pyplot as plt

    rows = []
    # one row file per run, as the rules write them
    for k, row in enumerate(default.to_dict("records")):
        rows.append(tmp_path / f"row{k}.csv")
        pd.DataFrame([row]).to_csv(rows[-1], index=False)
    implied.to_csv(tmp_path / "regime_profit.csv", index=False)
    residuals.to_csv(tmp_path / "residuals.csv", index=False)
    # the inputs tables and tariffs of the regime tests (4 vertiports, a tariff without prices)
    tables = regime_tables()
    names = {"vertiports": "vertiports", "routes": "routes", "daily": "daily", "by_step": "demand",
             "prices": "prices"}
    for key, name in names.items():
        tables[name].to_csv(tmp_path / f"{key}.csv", index=False)
    fit = {**fit, "suppliers": SUPPLIERS, "parameters": {**fit["parameters"], "range_factor": 1.1,
           "price_supplier": "hidden", "prices": {"day": 0.3, "night": 0.2}}}  # fmt: skip
    (tmp_path / "parameters.json").write_text(json.dumps(fit))
    build = {
        "cases": [{"case": c, "M": M, "N": N, "block": b,
                   "block_start": {"HDB": "15:30", "MDB": "09:00"}[b],
                   "steps": 6, "step_minutes": 30, "pads": -(-N // 2)}
                  for c, (M, N, b) in CASES.items()],
        "aircraft": AIRCRAFT, "economics": ECON, "min_daily_demand": 1, "suppliers": SUPPLIERS,
        "base_size": 3,
    }  # fmt: skip
    out = tmp_path / "out"
    outputs = {
        "gaps_csv": out / "regime_gaps.csv",
        "summary": out / "regime_gap_summary.csv",
        "bounds": out / "aircraft_bound.csv",
        "readme": out / "readme_block.md",
        "notes": out / "study_regime.rst",
        "notes_html": out / "study_regime.html",
        "profit_png": out / "p.png",
        "profit_pdf": out / "p.pdf",
        "fit_png": out / "f.png",
        "fit_pdf": out / "f.pdf",
    }
    for name in (
        "regime_gap_ma_dqn",
        "regime_gap_greedy",
        "regime_gap_summary",
        "regime_fit",
        "regime_parameters",
    ):
        for ext in ("md", "tex", "html"):
            outputs[f"{name}_{ext}"] = out / f"{name}.{ext}"
    out.mkdir()
    sm = Named(
        input=Named(
            default_rows=[str(r) for r in rows],
            regime_profit=str(tmp_path / "regime_profit.csv"),
            residuals=str(tmp_path / "residuals.csv"),
            parameters=str(tmp_path / "parameters.json"),
            study=[str(REPO / "resources/study/profits.csv")],
            **{key: str(tmp_path / f"{key}.csv") for key in names},
        ),
        output=Named({k: str(v) for k, v in outputs.items()}),
        params=Named(methods=["greedy", "ma_dqn"], dpi=40, **build),
        log=[],
    )
    script = REPO / "workflow/scripts/report_study_regime.py"
    runpy.run_path(str(script), init_globals={"snakemake": sm})
    for k, path in outputs.items():
        assert path.exists() and path.stat().st_size > 0, k
    gaps = pd.read_csv(outputs["gaps_csv"])
    assert set(gaps["method"]) == {"ma_dqn", "greedy"}
    assert {"study_gap", "default_gap", "default_gap_std", "implied_gap", "implied_gap_std"} <= set(
        gaps.columns
    )
    assert len(pd.read_csv(outputs["summary"])) == 6  # (greedy, ma_dqn) x (study, default, implied)
    assert "MA-DQN" in outputs["regime_gap_ma_dqn_md"].read_text()
    assert re.search(r"\\begin\{tabular\}", outputs["regime_fit_tex"].read_text())
    bounds = pd.read_csv(outputs["bounds"]).set_index("block")
    assert bounds.loc["HDB", "study_case"] == "M3_N5_HDB"  # 4100 / 5 per aircraft beats 8100 / 10
    assert bounds.loc["HDB", "study_per_aircraft"] == pytest.approx(820.0)
    # a longer range (same battery) lets one aircraft earn more
    assert (bounds["bound_implied"] > bounds["bound_default"]).all()
    assert "What demand and route lengths cannot explain" in outputs["notes"].read_text()
    block = outputs["readme"].read_text()
    assert "on 1 of 3 cases" in block and "| MA-DQN |" in block and "| Greedy |" in block
    from deepdispatch.report.readme import replace_block

    text = "a\n<!-- study_regime:start -->\nold\n<!-- study_regime:end -->\nb\n"
    assert replace_block(text, block, "study_regime") == text.replace("old\n", block)
    with pytest.raises(ValueError, match="study_regime:start"):
        replace_block("no markers", block, "study_regime")
    plt.close("all")
