"""`pipette design`: problem files (one-line errors), the optimiser's resume, a problem with a known
optimum, and the command end to end on a small problem."""

import json
import math
import pathlib

import numpy as np
import pytest
from scipy.optimize import brentq

import icsi_pipette as ip
from icsi_pipette.models import problem as problems

CASE = """
[case]
name = "small"
[pipette]
length = 1.1e-3
outer_diameter = 10e-6
inner_diameter = 8e-6
youngs_modulus = 63.4e9
[fill]
material = "mercury"
[medium]
damping = 0.025
[membrane]
contact = "spring"
stiffness = 0.45
[excitation]
amplitude = 12e-6
frequency = 6000.0
decay_rate = 1000.0
[output]
periods = 3.0
samples = 601
"""

PROBLEM = """
[problem]
name = "tiny"
base = "small.toml"
references = ["mercury", "empty"]
residual_periods = 1.0
[[variable]]
key = "medium.damping"
bounds = [0.005, 0.05]
[[objective]]
metric = "peak_deflection"
goal = "match"
target = TARGET
[optimizer]
seed = 3
popsize = 8
maxiter = 12
tol = 0
"""


def write(tmp_path, problem=PROBLEM, target=1.5e-5) -> pathlib.Path:
    (tmp_path / "small.toml").write_text(CASE)
    p = tmp_path / "tiny.toml"
    p.write_text(problem.replace("TARGET", repr(target)))
    return p


def peak_deflection(tmp_path, c: float) -> float:
    """Independent of sim/optimise.py: the analytic trace's max |w - b| in metres."""
    tr = ip.trace(ip.load_case(tmp_path / "small.toml").replace({"medium.damping": c}), "analytic")
    return float(np.max(np.abs(tr.w_star - tr.base_star)) * 12e-6)


def test_known_optimum_matches_root_finding_and_resume_recomputes_nothing(tmp_path):
    from icsi_pipette.studies import design

    write(tmp_path)
    target = peak_deflection(tmp_path, 0.0173)
    path = write(tmp_path, target=target)
    root = brentq(lambda c: peak_deflection(tmp_path, c) - target, 0.005, 0.05, xtol=1e-10)
    assert root == pytest.approx(0.0173, rel=1e-6)
    out = tmp_path / "out"
    s1 = design.run_problem(path, out_dir=out, progress=False, video=False)
    best = s1["scenarios"]["main"]["optimum"]["medium.damping"]
    assert best == pytest.approx(root, rel=2e-3)
    assert s1["scenarios"]["main"]["fast"]["peak_deflection_m"] == pytest.approx(target, rel=1e-3)
    assert s1["computed"] > 50 and s1["reused"] == 0
    assert abs(s1["scenarios"]["main"]["relative_difference"]["peak_deflection_m"]) < 0.02  # MuJoCo + holder
    rows = (out / "tiny.csv").read_text().splitlines()
    assert len(rows) == s1["evaluated"] + 1 and "medium.damping" in rows[0]
    # the second run takes every design from the journal: nothing recomputed, the same optimum
    s2 = design.run_problem(path, out_dir=out, progress=False, video=False)
    assert s2["computed"] == 0 and s2["reused"] == s1["evaluated"]
    assert s2["scenarios"]["main"]["optimum"] == s1["scenarios"]["main"]["optimum"]
    # an interrupted run (journal cut short, last line torn) recomputes only what is missing
    j = out / "tiny.journal.jsonl"
    lines = j.read_text().splitlines()
    j.write_text("\n".join(lines[:20]) + "\n" + lines[20][:15])
    s3 = design.run_problem(path, out_dir=out, progress=False, video=False)
    assert s3["computed"] == s1["evaluated"] - 20
    assert s3["scenarios"]["main"]["optimum"] == s1["scenarios"]["main"]["optimum"]
    assert json.loads((out / "tiny.json").read_text())["problem"] == "tiny"


BAD = [
    ("[problem]\nname = 'x'\n", "problem.base: missing"),
    ("[problm]\n", "[problm]: unknown table"),
    (PROBLEM.replace('key = "medium.damping"', 'key = "medium.dampng"'), "variable[0]: medium.dampng"),
    (PROBLEM.replace("bounds = [0.005, 0.05]", "bounds = [0.05, 0.005]"), "variable[0].bounds: medium.damping: low"),
    (PROBLEM.replace("bounds = [0.005, 0.05]", "bounds = [0.005]"), "variable[0].bounds: medium.damping: must be [low, high]"),
    (PROBLEM.replace("bounds = [0.005, 0.05]", 'choices = ["a"]'), "variable[0].choices"),
    (PROBLEM.replace('metric = "peak_deflection"', 'metric = "noise"'), "objective[0].metric: 'noise' is not one of"),
    (PROBLEM.replace('goal = "match"', 'goal = "best"'), "objective[0].goal: 'best' is not one of"),
    (PROBLEM.replace("target = TARGET", 'target = "gold"'), "objective[0].target: 'gold'"),
    (PROBLEM.replace("target = TARGET", "target = -1.0"), "objective[0].target: -1 is out of range"),
    (PROBLEM.replace("[optimizer]", "[optimizer]\nmethod = 'magic'"), "optimizer.method: 'magic'"),
    (PROBLEM.replace("seed = 3", "seed = 1.5"), "optimizer.seed: must be a whole number"),
    (PROBLEM + "\n[constraints]\nmin_inner = 6e-6\n", "constraints.min_inner: unknown key"),
    (PROBLEM + "\n[constraints]\nmax_outer_diameter = -1.0\n", "constraints.max_outer_diameter: -1 is out of range"),
    (PROBLEM.replace('key = "medium.damping"', 'key = "drive.shape"'), "variable[0].key: 'drive.shape': unknown drive key"),
    (PROBLEM.replace('key = "medium.damping"\nbounds = [0.005, 0.05]', 'key = "drive.shaper"\nchoices = ["zv", "zz"]'),
     "drive.shaper: 'zz' is not one of"),
    (PROBLEM.replace('key = "medium.damping"\nbounds = [0.005, 0.05]', 'key = "fill.material"\nchoices = ["empty", "gold"]'),
     "fill.material: 'gold' is not one of"),
    (PROBLEM.replace("bounds = [0.005, 0.05]", "bounds = [0.005, 50.0]"), "medium.damping = 50"),
    (PROBLEM.replace('key = "medium.damping"', 'key = "output.samples"'), "variable[0].key: 'output.samples': not a design"),
    (PROBLEM.replace('base = "small.toml"', 'base = "nowhere.toml"'), "problem.base: nowhere.toml: no such case"),
    (PROBLEM.replace('references = ["mercury", "empty"]', 'references = ["gold"]'), "problem.references"),
    (PROBLEM.replace("[[objective]]", "[[objective]]\nweight = 0"), "objective[0].weight: 0 is out of range"),
    ("[problem\n", "not valid TOML"),
]


@pytest.mark.parametrize("text,message", BAD, ids=[m[:28] for _, m in BAD])
def test_bad_problem_files_give_one_line_errors_naming_the_field(tmp_path, text, message):
    path = write(tmp_path, problem=text)
    with pytest.raises(problems.ProblemError if "TOML" not in message else ip.CaseError) as e:
        problems.load(path)
    assert message in str(e.value) and "\n" not in str(e.value), str(e.value)


def test_shear_force_needs_a_spring_tip(tmp_path):
    (tmp_path / "free.toml").write_text(CASE.replace('contact = "spring"\nstiffness = 0.45', 'contact = "free"'))
    path = write(tmp_path, problem=PROBLEM.replace("small.toml", "free.toml").replace(
        'metric = "peak_deflection"', 'metric = "shear_force"'))
    with pytest.raises(problems.ProblemError, match="shear_force needs a spring tip"):
        problems.load(path)


def test_bundled_problem_loads_and_constraints_bite():
    from icsi_pipette.sim import optimise

    prob = problems.load("mercury_free")
    assert [s.name for s in prob.scenarios] == ["paper", "community"]
    assert dict(prob.constraints)["min_inner_diameter"] == 6e-6
    row = optimise.evaluate({"index": 0, "key": "k", "problem": prob, "quick": True, "values": {
        "pipette.inner_diameter": 5e-6, "fill.material": "empty", "drive.shaper": "none"}})
    assert row["status"].startswith("infeasible: min_inner_diameter")
    assert optimise.objective(prob.scenarios[1], row, {}) > optimise.PENALTY
    row = optimise.evaluate({"index": 0, "key": "k", "problem": prob, "quick": True, "values": {
        "pipette.outer_diameter": 8e-6, "pipette.inner_diameter": 9e-6, "fill.material": "empty"}})
    assert row["status"].startswith("invalid: ") and "inner_diameter" in row["status"]


def test_cli_design_quick_on_the_small_problem(tmp_path, capsys):
    from icsi_pipette import cli

    path = write(tmp_path, problem=PROBLEM.replace("maxiter = 12", "maxiter = 2").replace("popsize = 8", "popsize = 3"),
                 target=1.5e-5)
    assert cli.main(["design", str(path), "--out", str(tmp_path / "o"), "--no-video"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scenarios"]["main"]["objective"] < math.inf and (tmp_path / "o" / "history.png").is_file()
    assert (tmp_path / "o" / "main_trace.png").is_file()
    # the same designs on a process pool (sim/executors.py, one pool for the run): the same optimum
    assert cli.main(["design", str(path), "--out", str(tmp_path / "p"), "--no-video", "--workers", "2"]) == 0
    par = json.loads(capsys.readouterr().out)
    assert par["computed"] == out["computed"] and par["scenarios"]["main"]["optimum"] == out["scenarios"]["main"]["optimum"]
    assert cli.main(["design", str(tmp_path / "missing.toml")]) == 2
    assert "no such design problem" in capsys.readouterr().err


def test_nelder_mead_with_restarts_finds_the_known_optimum(tmp_path):
    from icsi_pipette.studies import design

    write(tmp_path)
    target = peak_deflection(tmp_path, 0.0173)
    path = write(tmp_path, problem=PROBLEM.replace("[optimizer]", "[optimizer]\nmethod = 'nelder_mead'\nrestarts = 2")
                 .replace("tol = 0", "tol = 1e-9"), target=target)
    s = design.run_problem(path, out_dir=tmp_path / "o", progress=False, video=False)
    assert s["scenarios"]["main"]["optimum"]["medium.damping"] == pytest.approx(0.0173, rel=1e-6)
