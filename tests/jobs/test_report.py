"""The report arithmetic on small hand-made episode lists, with hand-computed values."""

import json

import pytest

from cnnav.evaluation import PAPER_TABLE2, PAPER_TABLE3
from cnnav.jobs.report import (
    HEADING_TABLES,
    SequenceCell,
    compare_tables,
    episode_order,
    heading_csv,
    heading_markdown,
    heading_table,
    sequence_csv,
    sequence_markdown,
    sequence_table,
)
from cnnav.jobs.test import EpisodeResult, EpisodeSpec

T1 = 12.706204736174698  # t(0.975, 1)
T2 = 4.302652729749464  # t(0.975, 2)


def ep(policy, seq, seed, actions, collisions=0, finished=True, heading=None, contact=None,
       **kw):
    """An episode; ``contact`` (actions in contact) defaults to 3 x the collisions (events)."""
    spec = EpisodeSpec(
        policy=policy,
        sequence_name=seq,
        sequence=(1, 2, 3),
        arena="a",
        seed=seed,
        heading_deg=heading,
        max_actions=300,
    )
    return EpisodeResult(
        spec=spec,
        arena_name="a",
        actions=actions,
        collisions=collisions,
        contact_actions=3 * collisions if contact is None else contact,
        finished=finished,
        stop_reason="done" if finished else "max_actions",
        targets_found=(1, 2, 3) if finished else (1,),
        found_at=(4, 9, actions - 1) if finished else (4,),
        patterns_used=5,
        unseen_patterns=None,
        path_length_m=1.5,
        wall_s=0.25,
        **kw,
    )


EPISODES = [
    ep("random", "P0", 0, 100, collisions=10),
    ep("random", "P0", 1, 300, 30, finished=False),
    ep("fixed", "P0", 0, 200, 4),
    ep("fixed", "P0", 1, 200, 6),
    ep("learned", "P0", 0, 50, 1),
    ep("learned", "P0", 1, 150, 3),
    ep("learned", "X", 0, 80, 0),
]


def test_sequence_table_stats_unfinished_and_improvement():
    rows = sequence_table(EPISODES, ["P0", "P1", "X"], "actions", PAPER_TABLE2)
    assert list(rows) == ["P0", "X"]  # P1 has no episodes
    p0 = rows["P0"]
    assert list(p0.ours) == ["random", "fixed", "learned"]
    assert p0.ours["random"] == SequenceCell(
        mean=200.0,
        std=pytest.approx(141.42135624),
        ci95=pytest.approx(T1 * 100.0),
        n=2,
        unfinished=1,
        values=(100, 300),
        improvement=0.0,
    )
    assert p0.ours["fixed"] == SequenceCell(200.0, 0.0, 0.0, 2, 0, (200, 200), 0.0)
    learned = p0.ours["learned"]
    assert (learned.mean, learned.n, learned.unfinished, learned.values) == (100.0, 2, 0, (50, 150))
    assert learned.std == pytest.approx(70.710678) and learned.ci95 == pytest.approx(T1 * 50)
    # worst is 200 (random and fixed): 100 (200 - 100) / 200
    assert learned.improvement == 50.0
    assert p0.paper == PAPER_TABLE2["P0"]
    assert p0.paper_improvement == pytest.approx(
        {"random": 0.0, "fixed": 100 * 331 / 587, "learned": 100 * 441 / 587}
    )
    x = rows["X"]  # one policy, one run; a sequence the paper has not
    # one run: no standard deviation, no CI (None, not 0)
    assert x.ours == {"learned": SequenceCell(80.0, None, None, 1, 0, (80,), 0.0)}
    assert x.paper is None and x.paper_improvement is None


def test_sequence_table_of_collisions_and_a_row_of_zeros():
    rows = sequence_table(EPISODES, ["P0", "X"], "collisions", PAPER_TABLE3)
    c = rows["P0"].ours
    assert [c[p].mean for p in c] == [20.0, 5.0, 2.0]
    assert [c[p].values for p in c] == [(10, 30), (4, 6), (1, 3)]
    assert c["fixed"].improvement == pytest.approx(75.0)  # 100 (20 - 5) / 20
    assert c["learned"].improvement == pytest.approx(90.0)
    assert c["random"].unfinished == 1  # unfinished counts whatever the metric
    assert rows["X"].ours["learned"].improvement == 0.0  # worst is 0: no improvement


def test_table4_per_run_stats_and_per_seed_ci():
    eps = [
        ep("fixed", "table4", 0, 10, 1, heading=0.0),
        ep("fixed", "table4", 0, 20, 2, heading=180.0),
        ep("fixed", "table4", 1, 30, 3, heading=0.0),
        ep("fixed", "table4", 1, 40, 4, heading=180.0),
        ep("learned", "table4", 0, 5),
        ep("learned", "table4", 0, 7),
        ep("learned", "table4", 1, 9),
        ep("learned", "table4", 1, 11, finished=False),
        ep("learned", "table4", 2, 13),
        ep("learned", "table4", 2, 15),
        ep("random", "table4", 0, 999),
        ep("fixed", "P0", 0, 999),
    ]
    t4 = heading_table(eps)
    assert list(t4) == ["steps", "collisions", "contact_actions"]
    f, lr = t4["steps"].ours["fixed"], t4["steps"].ours["learned"]
    assert list(t4["steps"].ours) == ["fixed", "learned"]  # random is not in Table 4
    assert (f.mean, f.n, f.unfinished, f.seeds) == (25.0, 4, 0, 2)
    assert f.std == pytest.approx((500 / 3) ** 0.5)
    # per-seed means 15 and 35: std 14.142, CI t(1) 14.142 / sqrt(2)
    assert f.seed_means_ci95 == pytest.approx(T1 * 10.0)
    assert (lr.mean, lr.n, lr.unfinished, lr.seeds) == (10.0, 6, 1, 3)
    assert lr.std == pytest.approx(14**0.5)
    # per-seed means 6, 10, 14: std 4, CI t(2) 4 / sqrt(3)
    assert lr.seed_means_ci95 == pytest.approx(T2 * 4 / 3**0.5)
    fc = t4["collisions"].ours["fixed"]
    assert (fc.mean, fc.seed_means_ci95) == (2.5, pytest.approx(T1))
    assert t4["collisions"].ours["learned"].seed_means_ci95 == 0.0
    assert t4["steps"].paper == {"fixed": (170.0, 9.0), "learned": (62.3, 3.0)}
    ca = t4["contact_actions"].ours["fixed"]  # 3, 6, 9, 12: the second count, carried apart
    assert (ca.mean, ca.n, ca.seed_means_ci95) == (7.5, 4, pytest.approx(3 * T1))
    assert t4["contact_actions"].paper is None  # the paper counts contact events only
    md = heading_markdown(t4).splitlines()
    assert md[0] == "### Table 4: second arena, initial headings (mean ± std over runs)"
    assert md[-3:] == [
        "| number of steps | 25.0 ± 12.9 | 10.0 ± 3.7 (1/6 unfinished) | 170 ± 9 | 62.3 ± 3 |",
        "| number of collisions (contact events) | 2.5 ± 1.3 | 0.0 ± 0.0 (1/6 unfinished) "
        "| 15.7 ± 1.5 | 2.3 ± 1 |",
        "| number of actions in contact | 7.5 ± 3.9 | 0.0 ± 0.0 (1/6 unfinished) | – | – |",
    ]
    assert heading_csv(t4).splitlines() == [
        "metric,policy,mean,std,n,unfinished,seed_means_ci95,paper_mean,paper_std",
        "steps,fixed,25,12.91,4,0,127.1,170.0,9.0",
        "steps,learned,10,3.742,6,1,9.937,62.3,3.0",
        "collisions,fixed,2.5,1.291,4,0,12.71,15.7,1.5",
        "collisions,learned,0,0,6,1,0,2.3,1.0",
        "contact_actions,fixed,7.5,3.873,4,0,38.12,,",
        "contact_actions,learned,0,0,6,1,0,,",
    ]
    assert json.loads(json.dumps(t4["steps"].to_json())) == {
        "ours": {
            "fixed": {
                "mean": 25.0,
                "std": f.std,
                "n": 4,
                "unfinished": 0,
                "seed_means_ci95": f.seed_means_ci95,
                "seeds": 2,
            },
            "learned": {
                "mean": 10.0,
                "std": lr.std,
                "n": 6,
                "unfinished": 1,
                "seed_means_ci95": lr.seed_means_ci95,
                "seeds": 3,
            },
        },
        "paper": {"fixed": {"mean": 170.0, "std": 9.0}, "learned": {"mean": 62.3, "std": 3.0}},
    }


def test_an_empty_table4_has_its_rows_and_dashes():
    t4 = heading_table([ep("fixed", "P0", 0, 10)])
    assert all(r.ours == {} for r in t4.values())
    assert "| number of steps | – | – | 170 ± 9 | 62.3 ± 3 |" in heading_markdown(t4)
    assert heading_csv(t4).splitlines() == [
        "metric,policy,mean,std,n,unfinished,seed_means_ci95,paper_mean,paper_std"
    ]


def test_a_cell_in_markdown_and_csv():
    assert SequenceCell(200.0, 141.4, 1270.62, 2, 1, (100, 300), 0.0).text() == (
        "200.0 ± 1270.6 (1/2 unfinished)"
    )
    assert SequenceCell(80.0, 0.0, 0.0, 1, 0, (80,), 0.0).text() == "80.0"  # n = 1: no CI
    assert SequenceCell(80.0, 0.0, 0.0, 1, 1, (80,), 0.0).text() == "80.0 (1/1 unfinished)"
    assert SequenceCell(7.25, 1.0, 0.04, 3, 0, (7, 7, 8), 12.345).text() == "7.2 ± 0.0"
    rows = sequence_table(EPISODES, ["P0", "X"], "actions", PAPER_TABLE2)
    md = sequence_markdown("Table 2", rows).splitlines()
    assert md[0] == "### Table 2" and md[1] == "" and md[3] == "|" + "---|" * 9
    assert md[4:] == [
        "| P0 | 200.0 ± 1270.6 (1/2 unfinished) | 200.0 ± 0.0 | 100.0 ± 635.3 | 0.0 | 0.0 "
        "| 50.0 | 587 / 256 / 146 | 0.0 / 56.4 / 75.1 |",
        "| X | – | – | 80.0 | – | – | 0.0 | – | – |",
    ]
    assert sequence_csv(rows).split("\r\n") == [
        "sequence,policy,mean,std,ci95,n,unfinished,improvement,paper,paper_improvement",
        "P0,random,200,141.4,1271,2,1,0,587,0",
        "P0,fixed,200,0,0,2,0,0,256,56.39",
        "P0,learned,100,70.71,635.3,2,0,50,146,75.13",
        "X,learned,80,,,1,0,0,,",  # one run: std and CI blank
        "",
    ]


def test_cells_as_json_keep_the_tables_keys():
    cell = sequence_table(EPISODES, ["P0"], "actions", PAPER_TABLE2)["P0"].ours["random"]
    assert list(cell.to_json()) == [
        "mean",
        "std",
        "ci95",
        "n",
        "unfinished",
        "values",
        "improvement",
    ]
    assert cell.to_json()["values"] == [100, 300]
    tables = compare_tables(EPISODES, ["P0", "X"])
    assert list(tables.to_json()) == ["table2", "table3", "table4", "table5"]
    assert list(compare_tables(EPISODES, ["P0"], table5=False).to_json()) == [
        "table2", "table3", "table4"]
    assert tables.to_json()["table2"]["X"] == {
        "ours": {
            "learned": {
                "mean": 80.0,
                "std": None,
                "ci95": None,
                "n": 1,
                "unfinished": 0,
                "values": [80],
                "improvement": 0.0,
            }
        },
        "paper": None,
        "paper_improvement": None,
    }


def test_episode_results_as_json_and_back():
    e = ep("random", "P0", 1, 300, 30, finished=False, heading=90.0)
    d = json.loads(json.dumps(e.to_json()))
    assert list(d) == [
        "policy",
        "sequence_name",
        "sequence",
        "arena",
        "seed",
        "heading_deg",
        "model",
        "max_actions",
        "scenario",
        "arena_name",
        "actions",
        "collisions",
        "contact_actions",
        "finished",
        "stop_reason",
        "targets_found",
        "found_at",
        "patterns_used",
        "unseen_patterns",
        "path_length_m",
        "wall_s",
    ]
    assert d["sequence"] == [1, 2, 3] and d["found_at"] == [4]
    assert EpisodeResult.from_json(d) == e
    assert (d["collisions"], d["contact_actions"]) == (30, 90)
    # a file from before contact events: its collisions were actions in contact
    old = EpisodeResult.from_json({k: v for k, v in d.items() if k != "contact_actions"})
    assert (old.collisions, old.contact_actions) == (30, 30)
    lost = ep("fixed", "P0", 0, 3, error="link lost")
    assert "error" not in lost.to_json()
    moving = EpisodeResult.from_json(
        {**d, "scenario": "moving-target", "caught": True, "caught_at": 12}
    )
    assert moving.moving and list(moving.to_json())[-2:] == ["caught", "caught_at"]
    assert (moving.caught, moving.caught_at) == (True, 12)
    assert sorted([e, lost], key=episode_order) == [lost, e]


def test_table3_carries_the_actions_in_contact_beside_the_contact_events():
    rows = sequence_table(EPISODES, ["P0", "X"], "collisions", PAPER_TABLE3,
                          secondary="contact_actions")
    events, contact = rows["P0"].ours, rows["P0"].contact_actions
    assert [events[p].mean for p in events] == [20.0, 5.0, 2.0]
    assert [contact[p].values for p in contact] == [(30, 90), (12, 18), (3, 9)]
    assert [contact[p].mean for p in contact] == [60.0, 15.0, 6.0]
    assert rows["X"].contact_actions["learned"].values == (0,)
    md = sequence_markdown("Table 3", rows).splitlines()
    assert md[2].endswith("| Actions in contact R / F / L |") and md[3] == "|" + "---|" * 10
    assert md[4].endswith("| 60.0 ± 381.2 / 15.0 ± 38.1 / 6.0 ± 38.1 |")
    assert md[5].endswith("| – / – / 0.0 |")
    lines = sequence_csv(rows).split("\r\n")
    assert lines[0].endswith(",paper_improvement,contact_actions_mean,contact_actions_ci95")
    assert lines[2] == "P0,fixed,5,1.414,12.71,2,0,75,35,36.36,15,38.12"
    assert rows["P0"].to_json()["contact_actions"]["fixed"]["values"] == [12, 18]
    plain = sequence_table(EPISODES, ["P0"], "collisions", PAPER_TABLE3)  # no second count
    assert plain["P0"].contact_actions is None and "contact_actions" not in plain["P0"].to_json()
    assert "contact" not in sequence_csv(plain).splitlines()[0]


def test_table5_is_table4_of_the_third_arena_with_no_paper_values():
    t5_spec = HEADING_TABLES[1]
    assert (t5_spec.name, t5_spec.arena_key, t5_spec.paper) == ("table5", "third_arena", None)
    eps = [ep("fixed", "table5", 0, 40, 2, heading=0.0), ep("fixed", "table5", 1, 60, 4),
           ep("learned", "table5", 0, 30, 1), ep("learned", "table4", 0, 999, 99)]
    t5 = heading_table(eps, t5_spec)
    assert (t5["steps"].ours["fixed"].mean, t5["steps"].ours["fixed"].n) == (50.0, 2)
    assert t5["steps"].ours["learned"].n == 1  # Table 4's episode is not Table 5's
    assert t5["contact_actions"].ours["fixed"].mean == 9.0
    assert all(r.paper is None for r in t5.values())
    md = heading_markdown(t5, t5_spec).splitlines()
    assert md[0].startswith("### Table 5: generalisation, the third arena")
    assert md[4] == "| number of steps | 50.0 ± 14.1 | 30.0 | – | – |"  # one run: no std
    assert heading_csv(t5).splitlines()[1] == "steps,fixed,50,14.14,2,0,127.1,,"
    tables = compare_tables(eps, ["P0"])
    assert tables.table5 == t5 and tables.to_json()["table5"]["steps"]["paper"] is None
    assert tables.table4["steps"].ours["learned"].mean == 999.0


def test_a_report_without_figures_imports_no_drawing(config, tmp_path):
    """A sweep's per-cell reports and ``compare --no-figures`` write tables only, without
    importing matplotlib (0.3 s of a process's start)."""
    from importguard import no_import

    from cnnav.jobs.report import write_report

    with no_import("matplotlib", "cnnav.draw"):
        summary = write_report(tmp_path, config, EPISODES, {}, {}, [0, 1], None, figures=False)
    assert summary.figures == [] and summary.panels == [] and not list(tmp_path.glob("*.png"))
    assert json.loads((tmp_path / "table2.json").read_text())["P0"] == \
        summary.tables.table2["P0"].to_json()


def test_merge_curves_joins_runs_sorted_and_keeps_the_first_runs_shared_point():
    from cnnav.jobs.baseline_report import merge_curves

    def pt(actions, mean):
        return {"actions": actions, "seeds": 3, "mean": mean, "ci95": 1.0, "finished": 12,
                "runs": 12}

    small = {"cap": 2000, "sequences": ["P0", "P1"],
             "learners": {"sac": [pt(3000, 300.0), pt(15000, 210.0)],
                          "learned": [pt(15000, 330.0)]}}
    big = {"cap": 2000, "sequences": ["P0", "P1"],
           "learners": {"sac": [pt(150000, 150.0), pt(30000, 190.0)],
                        "learned": [pt(15000, 999.0), pt(150000, 280.0)],
                        "ppo": [pt(30000, 400.0)]}}
    m = merge_curves([small, big])
    assert m["cap"] == 2000 and m["sequences"] == ["P0", "P1"]
    assert [(p["actions"], p["mean"]) for p in m["learners"]["sac"]] == \
        [(3000, 300.0), (15000, 210.0), (30000, 190.0), (150000, 150.0)]
    # the shared point (15000) is the first run's, not the second's
    assert [(p["actions"], p["mean"]) for p in m["learners"]["learned"]] == \
        [(15000, 330.0), (150000, 280.0)]
    assert list(m["learners"]) == ["sac", "learned", "ppo"]
    with pytest.raises(ValueError, match="caps"):
        merge_curves([small, {**big, "cap": 1000}])
