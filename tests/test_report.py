"""Report stage: table layouts and formats, figures, captions, reproduction notes, README
status block, and (slow) the evaluate + report rules on fake producer outputs."""

from __future__ import annotations

import html.parser
import json
import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from deepdispatch.config import load_config
from deepdispatch.evaluate import gap_summary, gap_table, load_study, run_stats
from deepdispatch.report import figures as F
from deepdispatch.report import render as R
from deepdispatch.report import setup_tables as ST
from deepdispatch.report import tables as T
from deepdispatch.report.notes import find_missing, reproduction_notes
from deepdispatch.report.readme import END, START, replace_status_block, status_markdown
from deepdispatch.report.rst import rst_to_html
from deepdispatch.style import save_figure
from tests.conftest import REPO, run_snakemake

FIXTURES = Path(__file__).parent / "fixtures" / "report"

REPO_STUDY = Path(__file__).resolve().parents[1] / "resources" / "study"


@pytest.fixture(scope="module")
def study():
    return load_study(REPO / "resources/study")


@pytest.fixture(scope="module")
def profit():
    return pd.read_csv(FIXTURES / "profit_small.csv")


@pytest.fixture(scope="module")
def all_tables(profit, study):
    from deepdispatch.envs.joint import decode_joint_action

    stats, gaps = run_stats(profit), gap_table(profit)
    hyper = {"ma_dqn": [
        {"learning_rate": 5e-4, "net_arch": [256], "gamma": 0.99, "reward": "paper"},
        {"learning_rate": 1e-3, "net_arch": [256], "gamma": 0.99, "reward": "paper"}]}
    return [
        ST.action_space_table(decode_joint_action, 2, 2, study),
        ST.hyperparameter_table(hyper, study),
        T.profit_layout_table(stats, "opt", study),
        T.profit_layout_table(stats, "ma_dqn", study),
        T.profit_layout_table(stats, "greedy", study),
        T.gap_layout_table(gaps, "ma_dqn", study),
        T.m3n5_table(stats, gaps, study),
        T.cost_table(stats, study),
        T.gap_summary_table(gap_summary(gaps, study), study),
    ]


# --- format checks -------------------------------------------------------------------
def check_markdown(text: str) -> None:
    rows = [ln for ln in text.splitlines() if ln.startswith("|")]
    assert len(rows) >= 3, text
    widths = {len(re.findall(r"(?<!\\)\|", r)) for r in rows}
    assert len(widths) == 1, f"ragged Markdown table: {widths}\n{text}"
    assert re.fullmatch(r"\|(:?-+:?\|)+", rows[1]), rows[1]


def check_latex(text: str) -> None:
    assert text.count("\\begin{") == text.count("\\end{")
    for env in ("table", "tabular"):
        assert text.count(f"\\begin{{{env}}}") == 1 == text.count(f"\\end{{{env}}}")
    unescaped = re.sub(r"\\[{}]", "", text)
    assert unescaped.count("{") == unescaped.count("}"), "unbalanced braces"
    for rule in ("\\toprule", "\\midrule", "\\bottomrule"):
        assert rule in text
    spec = re.search(r"\\begin\{tabular\}\{((?:@\{\}|[^{}])*)\}", text).group(1)
    n_cols = len(re.sub(r"@\{\}", "", spec))
    body = text[text.index("\\toprule"): text.index("\\bottomrule")]
    for line in body.splitlines():
        if line.endswith("\\\\"):
            cells = len(re.findall(r"(?<!\\)&", line)) + 1
            spans = sum(int(s) - 1 for s in re.findall(r"\\multicolumn\{(\d+)\}", line))
            assert cells + spans == n_cols, f"{line!r}: {cells + spans} cells, expected {n_cols}"
    # no raw special characters outside commands and math
    stripped = re.sub(r"\$[^$]*\$|\\label\{[^}]*\}", "", text)
    assert not re.search(r"(?<!\\)[%#_]", stripped), "unescaped LaTeX special character"


class _Balanced(html.parser.HTMLParser):
    VOID = {"meta", "br", "img", "hr", "link"}

    def __init__(self):
        super().__init__()
        self.stack: list[str] = []

    def handle_starttag(self, tag, attrs):
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, f"</{tag}> closes {self.stack[-1:]}"
        self.stack.pop()


def check_html(text: str) -> None:
    p = _Balanced()
    p.feed(text)
    p.close()
    assert not p.stack, f"unclosed tags {p.stack}"


def test_every_table_renders_well_formed(all_tables, tmp_path):
    for t in all_tables:
        check_markdown(t.to_markdown())
        check_latex(t.to_latex())
        check_html(t.to_html())
        paths = R.write_table(t, tmp_path)
        assert [p.suffix for p in paths] == [".csv", ".md", ".tex", ".html"]
        assert all(p.stat().st_size > 0 for p in paths)
        pd.read_csv(paths[0])


def test_action_space_is_the_studys_table_1(all_tables):
    t = all_tables[0]
    assert list(t.body.index) == [f"a_{i}" for i in range(1, 10)]
    # Table 1 of the study: a_1 = (0, 0), a_2 = (0, 1), ..., a_9 = (2, 2)
    expected = [[a, b] for a in range(3) for b in range(3)]
    assert t.data[["aircraft_1", "aircraft_2"]].to_numpy().tolist() == expected


def test_profit_layout_puts_study_beside_ours(all_tables):
    t = all_tables[3]  # ma_dqn
    assert t.name == "profit_ma_dqn"
    assert list(t.body.columns) == [("N = 5", "ours"), ("N = 5", "study"), ("N = 10", "ours"),
                                    ("N = 10", "study")]
    assert list(t.body.index) == [("M = 3", "HDB"), ("M = 3", "MDB"), ("M = 4", "HDB")]
    # two seeds: mean +- sample std
    assert t.body.loc[("M = 3", "HDB"), ("N = 5", "ours")] == "980.00 \u00b1 14.14"
    assert t.body.loc[("M = 3", "HDB"), ("N = 5", "study")] == "7349.58"
    assert t.body.loc[("M = 3", "MDB"), ("N = 10", "ours")] == R.DASH
    assert set(t.data.columns) >= {"M", "block", "N5_ours", "N5_ours_std", "N5_study"}
    assert "$\\pm$" in t.to_latex()
    # a method the study did not publish has no study column
    greedy = all_tables[4]
    assert {q for _, q in greedy.body.columns} == {"ours"}


def test_gap_table_and_summary_values(all_tables):
    gap = all_tables[5]
    assert gap.body.loc[("M = 3", "MDB"), ("N = 5", "ours")] == "2.50 \u00b1 3.54"
    assert gap.body.loc[("M = 3", "MDB"), ("N = 5", "study")] == "0.31"
    summary = all_tables[8]
    assert summary.body.loc["MA-DQN", ("mean gap (%)", "ours")] == "2.00"
    assert summary.body.loc["MA-DQN", ("max gap (%)", "ours")] == "2.50 (M3_N5_MDB)"
    assert summary.body.loc["MA-DQN", ("mean gap (%)", "study")] == "1.75"


def test_gap_summary_table_with_runs(profit, study):
    from deepdispatch.evaluate import run_gaps

    t = T.gap_summary_table(gap_summary(gap_table(profit), study, runs=run_gaps(profit)), study)
    row = t.body.loc["MA-DQN"]
    assert row[("runs", "ours")] == "6" and row[("seeds per case", "ours")] == "2"
    assert row[("worst run (%)", "ours")] == "5.00 (M3_N5_MDB, seed 1)"
    lo, hi = (float(x) for x in row[("mean gap 95% CI (%)", "ours")].split("\u2013"))
    assert 0.0 <= lo < 2.0 < hi <= 5.0
    assert t.body.loc["Greedy", ("std over seeds (%)", "ours")] == "\u2013"  # one run per case
    assert "percentile bootstrap" in " ".join(t.notes)


def test_recipe_gap_table_sets_the_study_its_recipe_and_ours_side_by_side(profit, study):
    paper = profit[profit["method"] == "greedy"].assign(method="ma_dqn_paper", seed=0)
    gaps = gap_table(pd.concat([profit, paper], ignore_index=True))
    t = T.recipe_gap_table(gaps, "ma_dqn", study)
    assert t.name == "gap_recipes_ma_dqn"
    row = t.body.loc[("M = 3", "MDB")]
    assert row[("N = 5", "study")] == "0.31"  # the study's published MA-DQN gap
    assert row[("N = 5", "study's recipe")] == "25.00"  # the greedy plan posing as the recipe
    assert row[("N = 5", "ours")] == "2.50"
    assert "study's recipe: mean 20.00%" in " ".join(t.notes)


def test_m3n5_and_cost_tables(all_tables):
    m3 = all_tables[6]
    assert list(m3.body.index) == ["HDB", "MDB"]
    assert m3.body.loc["HDB", ("OPT profit ($)", "study")] == "7407.49"
    assert m3.body.loc["MDB", ("MA-DQN gap (%)", "study")] == "0.31"
    cost = all_tables[7]
    assert cost.body.loc[("all cases", "", "total"), "OPT solve (s)"] == "15.0"
    assert cost.body.loc[("study", "", "reported per case"), "OPT solve (s)"].endswith("3600")


def test_cost_table_gives_rollout_seconds_beside_training(profit, study):
    ma = profit[profit["method"] == "ma_dqn"]
    roll = ma.assign(method="ma_dqn_rollout", solve_seconds=4.0)
    cost = T.cost_table(run_stats(pd.concat([profit, roll], ignore_index=True)), study)
    col = "MA-DQN rollout + search (s)"
    assert list(cost.body.columns) == ["OPT solve (s)", "MA-DQN train (s)", col]
    assert cost.body.loc[("all cases", "", "total"), col] == f"{4.0 * ma['case'].nunique():.1f}"
    assert cost.body.loc[("all cases", "", "mean per case"), col] == "4.0"
    assert cost.body.loc[("study", "", "reported per case"), col] == R.DASH
    assert any("Rollout + search" in n for n in cost.notes)
    # without rollout rows the column is absent
    assert col not in T.cost_table(run_stats(profit), study).body.columns


def test_hyperparameters_as_used_beside_the_study(all_tables):
    t = all_tables[1]
    assert t.body.loc["Learning rate", ("MA-DQN", "study")] == "0.0005"
    assert t.body.loc["Learning rate", ("MA-DQN", "ours")].startswith("varies")
    assert t.body.loc["Hidden layers", ("MA-DQN", "ours")] == "1 [256]"
    assert t.body.loc["reward", ("MA-DQN", "ours")] == "paper"


def test_latex_escape():
    assert R.latex_escape("a_b & 5% $ #") == r"a\_b \& 5\% \$ \#"
    assert R.latex_escape("1 \u00b1 2") == r"1 $\pm$ 2"


# --- figures ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fake(tmp_path_factory):
    from tests.fixtures.report.fake_results import write_fake_results

    root = tmp_path_factory.mktemp("fake")
    write_fake_results(root, ["M3_N5_HDB", "M3_N10_HDB", "M4_N5_HDB"], seeds=[0, 1],
                       sa_cases=["M3_N5_HDB"], input_figures=False)
    return root


def _png_dpi(path: Path) -> float:
    from PIL import Image

    with Image.open(path) as im:
        return float(im.info["dpi"][0])


def test_every_figure_is_written_as_png_300_dpi_and_pdf(fake, study, tmp_path):
    from deepdispatch.instance import load_instance
    from deepdispatch.results import collect_rows

    r = fake / "results"
    inst = load_instance(r / "instances/M4_N5_HDB.json")
    plan = pd.read_csv(r / "plans/ma_dqn/seed0/M4_N5_HDB.csv")
    opt = pd.read_csv(r / "plans/opt/M4_N5_HDB.csv")
    profit = collect_rows(sorted((r / "rows").rglob("*.csv")))
    stats, gaps = run_stats(profit), gap_table(profit)
    curves = {s: pd.read_csv(r / f"train/ma_dqn/seed{s}/M4_N5_HDB/curve.csv") for s in (0, 1)}
    figs = {
        "training_curve": F.training_curve_figure(curves, case="M4_N5_HDB",
                                                  opt_reward=F.optimum_reward(inst, opt, "paper"),
                                                  opt_profit=float(opt["profit"].sum()),
                                                  study_note="study"),
        "dispatch": F.dispatch_figure(inst, plan, case="M4_N5_HDB", method_label="MA-DQN"),
        "passengers": F.passengers_figure(inst, plan, case="M4_N5_HDB", method_label="MA-DQN"),
        "financial": F.financial_figure({"ma_dqn": plan, "opt": opt}, case="M4_N5_HDB"),
        "gap_heatmap": F.gap_heatmap_figure(gaps, "ma_dqn", study=study),
        "gap_heatmap_missing": F.gap_heatmap_figure(gaps, "sa_dqn_none", study=study),
        "profit_vs_n": F.profit_vs_n_figure(stats, study=study),
        "compute_cost": F.cost_figure(stats, study=study),
        "placeholder": F.placeholder_figure("nothing"),
    }
    for name, fig in figs.items():
        png, pdf = tmp_path / f"{name}.png", tmp_path / f"{name}.pdf"
        save_figure(fig, png, pdf, dpi=300)
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert pdf.read_bytes()[:5] == b"%PDF-"
        assert _png_dpi(png) == pytest.approx(300, abs=1)


def test_plan_arrays_and_rewards(fake):
    from deepdispatch.dynamics import simulate
    from deepdispatch.instance import load_instance

    r = fake / "results"
    inst = load_instance(r / "instances/M3_N5_HDB.json")
    opt = pd.read_csv(r / "plans/opt/M3_N5_HDB.csv")
    p = F.PlanArrays(opt)
    assert p.location.shape == (inst.T + 1, inst.N)
    assert p.per_step()["profit"].sum() == pytest.approx(opt["profit"].sum())
    traj = simulate(inst, p.location[0], p.action)
    assert np.array_equal(traj.location, p.location[:-1])
    dollar = F.optimum_reward(inst, opt, "dollar")
    assert dollar == pytest.approx(opt["profit"].sum() / (inst.capacity * inst.l_max))
    assert np.isfinite(F.optimum_reward(inst, opt, "paper"))
    assert np.isnan(F.optimum_reward(inst, opt, "something else"))


# --- captions ----------------------------------------------------------------------------------
def test_every_report_output_has_a_caption_that_renders():
    import jinja2
    from docutils.core import publish_parts

    smk = (REPO / "workflow/rules/report.smk").read_text()
    names = set(re.findall(r'caption\("([a-z0-9_]+)"\)', smk))
    names |= set(re.findall(r'tagged_table\(\s*f?"[^"]+",\s*"([a-z0-9_]+)"', smk))
    assert {"profit_table", "gap_table", "training_curve", "dispatch", "passengers", "financial",
            "gap_heatmap", "profit_vs_n", "compute_cost", "input_figure", "reproduction_notes",
            "action_space_table", "hyperparameters_table", "m3_n5_table",
            "compute_cost_table"} <= names
    config = load_config(REPO / "config/config.yaml", REPO / "config/test.yaml")
    env = jinja2.Environment()
    for name in sorted(names) + ["workflow"]:
        path = REPO / "workflow/report" / f"{name}.rst"
        assert path.exists(), f"missing caption {path}"
        sm = SimpleNamespace(config=config,
                             params=SimpleNamespace(case="M3_N5_HDB", method="ma_dqn", seed=0),
                             wildcards=SimpleNamespace(method="ma_dqn", name="network_map"))
        text = env.from_string(path.read_text()).render(snakemake=sm)
        assert "test" in text, f"{name}: caption does not name the config"
        parts = publish_parts(text, writer="html", settings_overrides={"halt_level": 2})
        assert parts["body"].strip()


def test_every_output_flagged_for_the_report_has_a_caption():
    smk = (REPO / "workflow/rules/report.smk").read_text()
    for m in re.finditer(r"report\(\s*\n?\s*([^,]+),(.*?)\)", smk, flags=re.S):
        if "def " in m.group(0) or "path" == m.group(1).strip():
            continue
        assert "caption=" in m.group(2), m.group(0)


# --- notes and README ----------------------------------------------------------------------------
def list_tables(rst: str) -> list[list[list[str]]]:
    """The rows (header first) of every ``list-table`` of an rst text, cells as written."""
    tables, rows = [], None
    for line in rst.splitlines():
        if line.startswith(".. list-table::"):
            rows = []
            tables.append(rows)
        elif rows is not None and line.startswith("   * -"):
            rows.append([line[6:].strip()])
        elif rows is not None and line.startswith("     -"):
            rows[-1].append(line[6:].strip())
        elif rows is not None and line and not line.startswith("   "):
            rows = None
    return tables


def section_table(rst: str, title: str) -> list[list[str]]:
    """The first list-table after the section heading ``title``."""
    part = rst.split(f"\n{title}\n", 1)[1]
    return list_tables(part)[0]


def check_rst(rst: str) -> None:
    """docutils renders it without a warning; no Python dict repr, no bullet without a key."""
    from docutils.core import publish_parts

    publish_parts(rst, writer="html", settings_overrides={"report_level": 2, "halt_level": 2})
    assert "{'" not in rst and "': " not in rst, "a Python dict printed raw"
    assert not re.search(r"^\s*- :", rst, flags=re.M), "a bullet line with an empty key"


# the inputs stage's metadata as results/inputs/metadata.json holds it (offline run)
INPUTS_METADATA = {
    "data_sources": {
        "commute flows": {"requested": "auto", "used": ["acs2009_2013"],
                          "message": "flows: auto -> offline embedded ACS 2009-2013 "
                                     "because download failed"},
        "departure curves": {"requested": "auto",
                             "used": ["departures: auto -> offline Census 2000 table"],
                             "message": "departures: auto -> offline Census 2000 table"},
        "mode choice coefficients": {"used": ["estimated: statsmodels ConditionalLogit"]},
        "network": {"used": ["airportsdata coordinates"]},
    },
    "tariffs": {
        "amp_ev_tou": {"supplier": "Alameda Municipal Power",
                       "status": "verified (periods and prices)", "effective_date": None,
                       "prices_present": True},
        "pge_bev": {"supplier": "PG&E", "status": "periods verified; prices not found (null)",
                    "effective_date": "2023-03-01", "prices_present": False},
    },
    "missing": ["PG&E (pge_bev): periods verified; prices not found (null)"],
    "suppliers_with_price_per_step": {"min": 1, "max": 1},
    "deviations": [
        "commute flows: flows: auto -> offline embedded ACS 2009-2013 because download failed",
        "departure curves: departures: auto -> offline Census 2000 table",
        "electricity price: mean over 1..1 supplier(s) with a price in force; missing: PG&E"],
}


def profile_runs(profile: str, method: str, **run) -> list[dict]:
    """One run's hyperparameters.json of ``method`` trained with ``profile``."""
    import dataclasses

    from deepdispatch.agents.profiles import PROFILES

    algo = method.removesuffix("_paper")
    hyper = dataclasses.asdict(PROFILES[profile][algo])
    hyper["net_arch"] = list(hyper["net_arch"])
    return [{"profile": profile, "method": method, **hyper, "seed": 0, "case": "M3_N5_HDB",
             "library": "stable-baselines3 2.9.2", "timesteps": 4500, **run}]


def test_reproduction_notes_list_deviations(profit, study):
    config = load_config(REPO / "config/config.yaml", REPO / "config/test.yaml")
    hyper = {"ma_dqn": profile_runs("improved", "ma_dqn"),
             "sa_dqn": profile_runs("improved", "sa_dqn"),
             "ma_dqn_paper": profile_runs("paper", "ma_dqn_paper")}
    rst = reproduction_notes(config, profit.assign(solver="highs"), hyper, INPUTS_METADATA, study)
    check_rst(rst)

    # settings: key | study | here, the config's differences then every differing hyperparameter
    settings = section_table(rst, "Settings that differ from the study")
    assert settings[0] == ["setting", "study", "here"]
    rows = {r[0].strip("`"): r[1:] for r in settings[1:]}
    assert rows["grid.M"] == ["3, 4, 5", "3"]  # the test grid differs from the study's
    assert rows["ma_dqn.reward"] == ["paper (Eq. 7 and 10, normalised)", "dollar"]
    assert rows["ma_dqn.learning_rate"] == ["0.0005", "0.001"]  # the study's published value
    assert rows["sa_dqn.learning_rate"] == ["1e-05", "0.001"]
    assert rows["ma_dqn.masking"] == ["not published (recipe: false)", "true"]
    assert rows["sa_dqn.episodes"] == ["not published (recipe: 5000)", "15000"]  # training length
    assert "ma_dqn.buffer_size" not in rows  # the same as the study's
    assert not any(k.startswith("ma_dqn_paper.") for k in rows)  # the recipe as defined
    assert all(len(r) == 3 for r in settings)

    # data sources: one row per input, the study's and this run's side by side
    sources = section_table(rst, "Data sources")
    assert sources[0] == ["input", "the study's source", "this run's source", "note"]
    by_input = {r[0]: r[1:] for r in sources[1:]}
    assert set(by_input) == {"commute flows", "departure curves", "mode choice coefficients",
                             "electricity price", "network"}
    study_src, used, note = by_input["commute flows"]
    assert study_src.startswith("LEHD LODES 2019") and used == "acs2009\\_2013"
    assert note.startswith("requested auto; flows: auto -> offline embedded ACS")
    assert by_input["departure curves"][2] == "requested auto"  # the message is the source itself
    assert by_input["electricity price"][2].startswith("mean over 1..1 supplier(s)")
    assert by_input["network"][0] == "not listed by the study"
    tariffs = list_tables(rst)[2]
    assert [r[0] for r in tariffs[1:]] == ["``amp_ev_tou``", "``pge_bev``"]
    assert tariffs[2][1:] \
        == ["PG&E", "periods verified; prices not found (null)", "2023-03-01", "no"]

    # missing values: one row per value, each with its path (tariff facts counted once)
    missing = section_table(rst, "Missing input values (e.g. tariff values)")
    paths = [r[0].strip("`") for r in missing[1:]]
    assert "prices.suppliers.pge_bev.periods[0].price_per_kwh" in paths
    assert all(paths) and len(paths) == len(set(paths))
    assert not any(p.startswith(("tariffs.", "missing")) for p in paths)

    assert "Gurobi" in rst and "highs" in rst
    rl = next(line for line in rst.splitlines() if line.startswith("- **ma\\_dqn\\_paper**"))
    # the study's method of the recipe
    assert "stable-baselines3" in rl and "(study: Ray RLlib)" in rl
    html_text = rst_to_html(rst)
    assert "<html" in html_text and "Reproduction notes" in html_text \
        and html_text.count("<table") == 4


def test_reproduction_notes_of_unknown_metadata_and_partial_runs(profit, study):
    """Metadata keys the tables do not know are listed by path; a run's record without the
    keys of a profile compares what it has."""
    config = load_config(REPO / "config/config.yaml", REPO / "config/test.yaml")
    meta = {"flows": {"source": "acs2009_2013"},
            "prices": {"pge": {"peak": None, "missing": ["super_off_peak price"]},
                       "list": [{"a": 1}]},
            "deviations": ["flows from ACS instead of LODES 2019"]}
    hyper = {"ma_dqn": [{"reward": "dollar", "library": "stable-baselines3 2.9.2",
                         "total_timesteps": 10}]}
    rst = reproduction_notes(config, profit.assign(solver="highs"), hyper, meta, study)
    check_rst(rst)
    assert "flows from ACS instead of LODES 2019" in rst
    assert "- ``flows.source``: acs2009\\_2013" in rst and "- ``prices.list[0].a``: 1" in rst
    rows = {r[0].strip("`"): r[1:]
            for r in section_table(rst, "Settings that differ from the study")[1:]}
    assert rows["ma_dqn.reward"][1] == "dollar" \
        and not any(k.startswith("ma_dqn.learning") for k in rows)
    missing = {r[0].strip("`"): r[1]
               for r in section_table(rst, "Missing input values (e.g. tariff values)")[1:]}
    assert missing["prices.pge.peak"] == "no value" \
        and missing["prices.pge"] == "super\\_off\\_peak price"
    assert "dollar" in rst


def test_find_missing():
    assert find_missing({"a": {"b": None, "c": 1}, "missing": ["x"], "d": [{"missing": "y"}]}) == [
        "a.b: no value", "missing: x", "d[0]: y"]


def test_readme_block_replaced_between_markers(profit):
    summary = gap_summary(gap_table(profit))
    block = status_markdown(profit, summary, run_name="test")
    # 4 cases x 2 seeds
    assert "| MA-DQN | 8 | 4 | 2.00 | \u2013 | 2.50 | \u2013 | \u2013 | 380 |" in block
    # with the study's published summary, its figures stand beside ours
    from deepdispatch.evaluate import load_study

    study = load_study(REPO_STUDY)
    block = status_markdown(profit, gap_summary(gap_table(profit), study), run_name="test")
    assert "| MA-DQN | 8 | 4 | 2.00 | \u2013 | 2.50 | 1.75 | 4.05 | 380 |" in block
    # with the runs, the mean's bootstrap interval too
    from deepdispatch.evaluate import run_gaps

    block = status_markdown(profit, gap_summary(gap_table(profit), study, runs=run_gaps(profit)),
                            run_name="test")
    row = next(line for line in block.splitlines() if line.startswith("| MA-DQN |"))
    lo, hi = (float(x) for x in row.split(" | ")[4].split("\u2013"))
    assert lo < 2.0 < hi and row.endswith("| 2.50 | 1.75 | 4.05 | 380 |")
    text = f"# deepdispatch\n\nintro\n{START}\nold\n{END}\n\nrest\n"
    new = replace_status_block(text, block)
    assert new.startswith("# deepdispatch\n\nintro\n") and new.endswith(f"{END}\n\nrest\n")
    assert "old" not in new and block.strip() in new
    assert replace_status_block(new, block) == new  # idempotent
    with pytest.raises(ValueError, match="markers"):
        replace_status_block("no markers", block)


def test_update_readme_script(tmp_path, profit):
    tables = tmp_path / "tables"
    tables.mkdir()
    profit.to_csv(tables / "profit.csv", index=False)
    gap_summary(gap_table(profit)).to_csv(tables / "gap_summary.csv", index=False)
    readme = tmp_path / "README.md"
    readme.write_text(f"x\n{START}\n{END}\n")
    cmd = [sys.executable, str(REPO / "scripts/update_readme_status.py"), "--results", str(tables),
           "--readme", str(readme)]
    assert subprocess.run(cmd + ["--check"], capture_output=True).returncode == 1
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    assert "MA-DQN" in readme.read_text()
    assert subprocess.run(cmd + ["--check"], capture_output=True).returncode == 0


def test_update_readme_script_study_regime_block_alone(tmp_path):
    tables = tmp_path / "tables"
    readme = tmp_path / "README.md"
    text = f"x\n{START}\nkept\n{END}\n<!-- study_regime:start -->\nold\n<!-- study_regime:end -->\n"
    readme.write_text(text)
    cmd = [sys.executable, str(REPO / "scripts/update_readme_status.py"), "--results", str(tables),
           "--readme", str(readme), "--only", "study_regime"]
    assert subprocess.run(cmd, capture_output=True).returncode == 1  # the target has not run
    (tables / "study_regime").mkdir(parents=True)
    (tables / "study_regime/readme_block.md").write_text("| method | gap |\n")
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    # the status block untouched
    assert readme.read_text() == text.replace("old\n", "| method | gap |\n")


# --- the rules on fake producer outputs (slow: one snakemake run) -------------------------------
MY_RULES = ["profit_table", "gaps", "replay_check", "evaluate", "report_tables",
            "report_action_space", "report_hyperparameters", "report_training_curve",
            "report_worked_case", "report_gap_heatmap", "report_overview_figures",
            "report_input_figure", "report_notes", "readme_status", "report"]


@pytest.mark.slow
def test_evaluate_and_report_rules_on_fake_results(tmp_path):
    from tests.fixtures.report.fake_results import write_fake_results

    write_fake_results(tmp_path, ["M3_N5_HDB"], seeds=[0], sa_cases=["M3_N5_HDB"])
    args = ["evaluate", "report", "--cores", "1", "--configfile", str(REPO / "config/test.yaml"),
            "--allowed-rules", *MY_RULES]
    res = run_snakemake(args, tmp_path, timeout=600)
    assert res.returncode == 0, (res.stdout + res.stderr)[-4000:]
    res = run_snakemake([*args, "--report", "report.html"], tmp_path, timeout=600)
    assert res.returncode == 0, (res.stdout + res.stderr)[-4000:]
    text = (tmp_path / "report.html").read_text()
    expected = ["profit_opt.html", "profit_ma_dqn.html", "profit_sa_dqn.html", "profit_greedy.html",
                "profit_random.html", "gap_ma_dqn.html", "gap_sa_dqn.html", "m3_n5_methods.html",
                "compute_cost.html", "gap_summary.html", "replay_check.html", "action_space.html",
                "hyperparameters.html", "training_curve_M3_N5_HDB.png", "dispatch_M3_N5_HDB.png",
                "passengers_M3_N5_HDB.png", "financial_M3_N5_HDB.png", "gap_heatmap_ma_dqn.png",
                "profit_vs_n.png", "compute_cost.png", "network_map.png", "demand_by_route.png",
                "electricity_price.png", "reproduction_notes.html"]
    for name in expected:
        assert name in text, f"{name} missing from the report"
    check = pd.read_csv(tmp_path / "results/tables/replay_check.csv")
    assert check["ok"].all()
    notes = (tmp_path / "results/report/reproduction_notes.rst").read_text()
    assert "Data sources" in notes and "Missing input values" in notes
    # the configured tariffs lack PG&E's prices
    assert re.search(r"``prices\.suppliers\.\w+\.periods\[0\]\.price_per_kwh``\n\s+- no value",
                     notes)
    check_rst(notes)
    assert json.loads((tmp_path / "results/inputs/metadata.json").read_text())


def test_replay_table_shows_seeds_as_integers():
    check = pd.DataFrame({"case": ["M3_N5_HDB"] * 2, "method": ["opt", "ma_dqn"],
                          "seed": [np.nan, 0.0], "replayed_profit": [1.0, 2.0],
                          "row_profit": [1.0, 2.0], "max_abs_diff": [0.0, 0.0], "ok": [True, True]})
    assert T.replay_table(check).body["seed"].tolist() == ["\u2013", "0"]
