"""ridax reproduce (ridax.reproduce): one report with every chapter-7 number, claim and figure."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from ridax.experiments import reports
from ridax.experiments import reproduce
from ridax.cli.app import main
from ridax.experiments.readings import Readings

SEEDS = 8


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """The report at 8 seeds, its sensitivity cut to one cheap alternative (a task-2 reading)."""
    out = tmp_path_factory.mktemp("report") / "r"
    original = reproduce.alternatives
    reproduce.alternatives = lambda: [("goal_radius", "1")]
    try:
        code = main(["reproduce", "--seeds", str(SEEDS), "--out", str(out), "--no-progress", "--walker-seeds", "0"])
    finally:
        reproduce.alternatives = original
    assert code == 0
    return out, (out / "report.md").read_text(), json.loads((out / "report.json").read_text())


def test_the_report_lists_every_figure_and_table_it_promises(report):
    out, markdown, data = report
    for name in reproduce.FIGURES:
        assert f"]({name})" in markdown, name
        with Image.open(out / name) as im:
            assert im.size[0] > 200 and len(im.convert("RGB").getcolors(1 << 20)) > 2  # not blank
    for section in ("## The thesis's numbers", "## The thesis's claims", "## Figures", "## Sensitivity"):
        assert section in markdown
    assert "| mean [95 % CI] |" in markdown and "Task 4's performance phase" in markdown and "trapped" in markdown
    assert "The objective's terms" in markdown
    for leg in range(1, 6):  # Table 7-1, both vehicles
        assert f"Table 7-1 leg {leg}" in markdown
    assert "goal_radius=1" in markdown and data["sensitivity"][0]["reading"] == "goal_radius"
    names = [n["name"] for n in data["measures"]["numbers"]]
    assert len(names) == 17 and sum("Table 7-1" in n for n in names) == 10
    assert len(data["measures"]["claims"]) == 11


def test_each_number_gives_the_distribution_and_the_share_as_good_as_the_thesis(report):
    _, _, data = report
    for number in data["measures"]["numbers"]:
        if number["as_good_as_thesis"] is None:  # the task-3 ratio: a ratio of means with its CI
            assert number["summary"]["ratio_of_means"][1] <= number["median"] <= number["summary"]["ratio_of_means"][2]
            continue
        share = number["as_good_as_thesis"]
        assert 0 <= share["ci95"][0] <= share["share"] <= share["ci95"][1] <= 1 and share["n"] == SEEDS
        if "Table 7-1" in number["name"]:  # capped legs are censored, never averaged
            assert "observed" in number["summary"] and "mean" not in number["summary"]


def test_the_sensitivity_row_reruns_only_what_the_reading_changes(report):
    _, _, data = report
    base, (row,) = data["measures"], data["sensitivity"]
    assert row["readings"]["goal_radius"] == "1"
    for mine, theirs in zip(base["numbers"], row["numbers"]):
        if mine["name"].startswith(("task 0", "task 1")):
            assert mine["median"] == theirs["median"], mine["name"]  # tasks 0 and 1 are the base run's
    # a task-2 reading reruns the vehicles trained on task 2: task 3's DA and task 4's instructor
    assert set(reproduce.affected("goal_radius")) == {
        "task2",
        "task2-no-ri",
        "task2-frozen",
        "task3",
        "task3-no-ri",
        "task3-frozen",
        "task4-training",
        "task4",
        "task4-untaught",
    }
    assert set(reproduce.affected("task4_start")) == {"task4-training", "task4", "task4-untaught"}


def test_the_objective_is_the_documented_formula():
    """Medians' and means' log distances, 1 - the share as good as the thesis, claims failing;
    a censored number (no mean) and the task-3 ratio (no share) sit out the terms they lack."""
    measured = {
        "numbers": [
            {"distance": abs(np.log(11 / 12)), "mean_distance": 0.5, "as_good_as_thesis": {"share": 0.75}},
            {"distance": 0.0, "mean_distance": None, "as_good_as_thesis": {"share": 0.25}},
            {"distance": 0.2, "mean_distance": 0.2, "as_good_as_thesis": None},
        ],
        "claims": [{"holds": True}, {"holds": False}, {"holds": True}, {"holds": True}],
    }
    terms = reproduce.objective_terms(measured)
    assert terms == pytest.approx(
        {"median": np.mean([abs(np.log(11 / 12)), 0.0, 0.2]), "mean": 0.35, "implausible": 0.5, "claims": 0.25}
    )
    assert reproduce.objective(measured) == pytest.approx(sum(terms.values()))


def test_the_objective_sees_a_two_humped_count_that_the_median_hides():
    """Task 4 under the readings that froze its apprentice: the same median, far apart in the mean
    and in the share of seeds as good as the thesis's 1 collision."""
    free = np.array([0] * 60 + [1] * 20 + [3] * 20, float)
    humped = np.array([0] * 60 + [95] * 40, float)
    a, b = (reproduce._number("task 4", x, 1) for x in (free, humped))
    assert a["distance"] == b["distance"] and a["mean_distance"] < b["mean_distance"]
    assert a["as_good_as_thesis"]["share"] > b["as_good_as_thesis"]["share"]
    claims = [{"holds": True}]
    assert reproduce.objective({"numbers": [a], "claims": claims}) < reproduce.objective(
        {"numbers": [b], "claims": claims}
    )


def test_task_4s_trapped_share_and_the_thesiss_one_collision():
    summary = reports.trapped_summary(np.array([0, 1, 1, 2, 60, 97, 0, 3], float))
    assert summary["trapped"]["k"] == 2 and summary["as_good_as_thesis"]["k"] == 4 and summary["median"] == 1.5
    line = reports.format_trapped(summary)
    assert "trapped (>= 50) 25%" in line and "at most the thesis's 1 50%" in line


def test_alternatives_cover_every_reading_but_only_heading_conventions_that_face_free_cells():
    alternatives = reproduce.alternatives()
    names = {name for name, _ in alternatives}
    assert names == set(reproduce.READINGS)
    headings = [c for n, c in alternatives if n == "headings"]
    assert len(headings) == 5 and Readings().headings not in headings


@pytest.mark.parametrize(
    "argv,words",
    [
        (["--seeds", "3"], "at least 8 seeds"),
        (["--reading", "nope=1"], "unknown reading"),
    ],
)
def test_reproduce_bad_input_is_one_line(tmp_path, capsys, argv, words):
    assert main(["reproduce", *argv, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1 and not (tmp_path / "r").exists()


def test_the_walker_tables_sit_beside_the_thesis_with_their_claims():
    """Tables 5-1..5-5 as markdown, from the walker experiment's table and ordering (a synthetic
    run here; tests/test_walker.py runs the walker itself)."""
    from ridax.experiments import walker as experiment

    rng = np.random.default_rng(0)
    shape = (5, 4, 1)
    fake = {m: rng.uniform(1, 30, shape) for m in ("sensor_contacts", "collisions", "time_s")}
    fake.update(finished=np.ones(shape, bool), fell=np.zeros(shape, bool), strategies=np.arange(1, 6))
    markdown = reproduce.walker_markdown({"rows": experiment.table(fake), "claims": experiment.ordering(fake)})
    assert "## Tables 5-1 to 5-5: the walker" in markdown
    for s in range(1, 6):
        assert f"| {s} {experiment.NAMES[s]} |" in markdown
    assert "strategy 4 has fewer collisions than 1" in markdown and "/ 11.2" in markdown  # thesis: (7+11+15+12)/4


def test_the_claims_carry_benjamini_hochberg_p_beside_the_raw_ones(report):
    import scipy.stats

    import ridax

    _, markdown, data = report
    tests = reproduce.claim_tests(data["measures"]["claims"])
    assert len(tests) >= 15  # every leg's test too
    raw = np.asarray([t["p_value"] for t in tests])
    np.testing.assert_allclose([t["p_adjusted"] for t in tests], scipy.stats.false_discovery_control(raw), rtol=1e-12)
    assert " (BH " in markdown and "Benjamini-Hochberg" in markdown
    assert data["versions"]["ridax"] == ridax.__version__
