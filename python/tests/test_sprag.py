"""The package against the command line: the same library code, so the same answers."""

from __future__ import annotations

import json
import signal
import threading
import time
import _thread
from pathlib import Path

import pytest

import sprag
from conftest import STUDY, cli_json, few_candidates_text, replace_key, run_cli, write_study


@pytest.fixture(scope="module")
def study() -> sprag.Study:
    return sprag.load_study(STUDY)


def without_wall_time(report: dict) -> dict:
    r = dict(report)
    assert isinstance(r.pop("wall_time_ms"), float)
    return r


def test_study_object(study):
    assert study.name == "slow_connect"
    assert study.unit_reading == "rad"
    assert study.objectives == ["peak_accel_rad_s2", "engagement_time_s"]
    assert study.long_types == ["A", "B", "C", "D", "E"]
    short, explicit = study.design("6E")
    assert short == "6E" and explicit.startswith("E@")
    assert "slow_connect" in repr(study)


@pytest.mark.parametrize("design", ["6E", "baseline", "12B", "G"])
def test_simulate_is_the_cli_json_bit_for_bit(study, optimize, design):
    py = without_wall_time(sprag.simulate(study, design))
    cli = without_wall_time(cli_json(optimize, "simulate", str(STUDY), "--design", design, "--json"))
    assert py == cli
    # Bit for bit: the same text for every number (json repr tells -0.0 from 0.0 too).
    assert json.dumps(py, sort_keys=True) == json.dumps(cli, sort_keys=True)
    assert py["metrics"] is not None and py["engine_version"] == sprag.ENGINE_VERSION


def test_trace_frame_has_the_documented_columns(study, optimize, tmp_path):
    report, trace = sprag.simulate(study, "6E", trace=True)
    n = len(report["sprags"])
    assert n == 15
    expected = [c for c in sprag.TRACE_COLUMNS if "{k}" not in c]
    for k in range(n):
        expected += [c.format(k=k) for c in sprag.TRACE_COLUMNS if "{k}" in c]
    assert list(trace.columns) == expected
    assert len(trace) > 10
    t = list(trace["t_s"])
    assert t == sorted(t) and t[0] >= 0.0
    # The command line's trace file has the same columns and values.
    csv = tmp_path / "trace.csv"
    run_cli(optimize, "simulate", str(STUDY), "--design", "6E", "--trace", str(csv))
    import pandas as pd

    cli = pd.read_csv(csv)
    assert list(cli.columns) == expected
    assert len(cli) == len(trace)
    for c in expected:
        assert (abs(cli[c] - trace[c]) <= 1e-9 * (1.0 + abs(trace[c]))).all(), c
    # Without a trace: the report alone, the same as with one (but the wall time).
    assert without_wall_time(sprag.simulate(study, "6E")) == without_wall_time(report)


def test_trace_frame_kinds():
    cols = [("t_s", [0.0, 1.0]), ("x", [2.0, 3.0])]
    pd = pytest.importorskip("pandas")
    assert isinstance(sprag.trace_frame(cols, "pandas"), pd.DataFrame)
    assert isinstance(sprag.trace_frame(cols), pd.DataFrame)
    with pytest.raises(ValueError):
        sprag.trace_frame(cols, "numpy")


def test_polars_trace_when_installed():
    pl = pytest.importorskip("polars")
    assert list(sprag.trace_frame([("t_s", [0.0])], "polars").columns) == ["t_s"]
    assert isinstance(sprag.trace_frame([("t_s", [0.0])], "polars"), pl.DataFrame)


def test_statics_and_liftoff_are_the_cli_json(study, optimize):
    assert sprag.statics(study) == cli_json(optimize, "statics", str(STUDY), "--json")
    cli = cli_json(optimize, "simulate", str(STUDY), "--design", "6E", "--scenario", "liftoff", "--json")
    assert sprag.liftoff(study, "6E") == cli


def test_bad_study_raises_with_key_and_line(tmp_path):
    text = STUDY.read_text(encoding="utf-8")
    bad = replace_key(text, "sprag_count", 'sprag_count = "fifteen"')
    line = next(i + 1 for i, l in enumerate(bad.split("\n")) if l.startswith("sprag_count"))
    path = write_study(tmp_path, "bad.toml", bad)
    with pytest.raises(sprag.StudyError) as e:
        sprag.load_study(path)
    assert isinstance(e.value, ValueError)
    msg = str(e.value)
    assert f"{path}:{line}" in msg and "clutch.sprag_count" in msg, msg
    problems = e.value.problems
    assert any(
        f == str(path) and ln == line and key == "clutch.sprag_count" and m for f, ln, key, m in problems
    ), problems


def test_unknown_key_and_missing_file(tmp_path):
    text = STUDY.read_text(encoding="utf-8").replace("[clutch]\n", "[clutch]\nsprag_colour = 3\n", 1)
    with pytest.raises(sprag.StudyError) as e:
        sprag.load_study(write_study(tmp_path, "unknown.toml", text))
    assert any(key == "clutch.sprag_colour" and line > 0 for _, line, key, _ in e.value.problems), e.value.problems
    with pytest.raises(sprag.StudyError):
        sprag.load_study(tmp_path / "no_such_study.toml")


def test_bad_design_raises_spec_error(study):
    with pytest.raises(sprag.SpecError):
        sprag.simulate(study, "7Q")
    with pytest.raises(sprag.SpecError, match=r"design 2 \(`nonsense`\)"):
        sprag.evaluate(study, ["6E", "nonsense"], no_cache=True)
    with pytest.raises(TypeError):
        sprag.evaluate(study, "6E", no_cache=True)


def cli_evaluate(optimize, cache: Path, designs: list[str]) -> list[dict]:
    p = run_cli(optimize, "evaluate", str(STUDY), "--cache-dir", str(cache), "--jobs", "1",
                stdin="".join(d + "\n" for d in designs))
    return [json.loads(l) for l in p.stdout.splitlines()]


def same_but_source(a: dict, b: dict) -> bool:
    return {k: v for k, v in a.items() if k != "source"} == {k: v for k, v in b.items() if k != "source"}


def test_evaluate_agrees_with_the_cli_and_shares_its_cache(study, optimize, tmp_path):
    cache = tmp_path / "cache"
    designs = ["6E", "3E", "12B", "baseline"]
    # Python first: simulated (or screened); then the command line reads them from the cache.
    py = sprag.evaluate(study, designs, cache_dir=cache, jobs=2)
    assert [a["line"] for a in py] == [1, 2, 3, 4]
    assert {a["source"] for a in py} <= {"simulated", "screened"}
    assert any(a["source"] == "simulated" for a in py)
    cli = cli_evaluate(optimize, cache, designs)
    for p, c in zip(py, cli, strict=True):
        assert same_but_source(p, c), (p, c)
        assert c["source"] == ("screened" if p["source"] == "screened" else "cache")
    # The other way round: the command line first, then Python reads its results.
    more = ["9E", "6D"]
    cli = cli_evaluate(optimize, cache, more)
    assert {a["source"] for a in cli} <= {"simulated", "screened"}
    py = sprag.evaluate(study, more, cache_dir=cache)
    for p, c in zip(py, cli, strict=True):
        assert same_but_source(p, c), (p, c)
        assert p["source"] == ("screened" if c["source"] == "screened" else "cache")
    # no_cache: simulated again, the same answer.
    again = sprag.evaluate(study, ["6E"], no_cache=True, jobs=1)
    assert again[0]["source"] == "simulated" and same_but_source(again[0], sprag.evaluate(study, ["6E"], cache_dir=cache)[0])


def test_evaluate_releases_the_interpreter(study):
    """Another Python thread runs while the evaluator works."""
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.005)

    t = threading.Thread(target=tick)
    t.start()
    try:
        started = time.monotonic()
        # Twenty engine runs (about 5 ms each on engine-4.7): long enough to count ticks in.
        designs = [f"{n}{t}" for t in "ABCDE" for n in (3, 6, 9, 12)]
        sprag.evaluate(study, designs, no_cache=True, jobs=1)
        took = time.monotonic() - started
    finally:
        stop.set()
        t.join()
    during = [x for x in ticks if started < x < started + took]
    assert took > 0.05 and len(during) >= 0.3 * took / 0.005, (took, len(during))


def test_ctrl_c_stops_evaluate_and_keeps_what_completed(study, tmp_path):
    """Ctrl-C (simulated with `_thread.interrupt_main`) once the first simulated result is in the cache:
    the call raises KeyboardInterrupt without running the rest, and what completed stays cached.

    The interrupt is tied to progress, not to a clock: the watcher sends it only after the first
    cache entry appears and only while the call is still running, so a fast machine cannot finish
    the work first and leave a stray KeyboardInterrupt for the next test. The list ends with forty
    slow layouts so that there is always work left to stop when the interrupt lands."""
    cache = tmp_path / "cache"
    quick = [f"{n}{t}" for n in (3, 6, 9, 12) for t in "ABCDE"]
    # 40 six-long layouts, about 0.2 s each at one thread here (the call about 9 s if nothing
    # stops it), so that work is left when the interrupt lands even on a much faster machine.
    slow = [f"E@0,1,2,3,{j},{k}" for j in range(4, 9) for k in range(j + 1, 15)]
    running = threading.Lock()
    state = {"running": True, "sent": False}

    def first_entry_written() -> bool:
        # A simulated design's result entry (`<key>.json`), not a screen verdict.
        return any(not p.name.endswith(".verdict.json") for p in cache.rglob("*.json"))

    def watch():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and state["running"]:
            if cache.is_dir() and first_entry_written():
                with running:
                    if state["running"]:
                        state["sent"] = True
                        _thread.interrupt_main()
                return
            time.sleep(0.002)

    # Python installs its Ctrl-C handler only where SIGINT is not ignored at start-up, and a
    # shell without job control starts background jobs with SIGINT ignored (`nohup … &`, some CI
    # runners): `interrupt_main` then does nothing. The test sets the default handler itself.
    previous_handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    started = time.monotonic()
    interrupted = False
    try:
        try:
            sprag.evaluate(study, quick + slow, cache_dir=cache, jobs=1)
        finally:
            with running:
                state["running"] = False
    except KeyboardInterrupt:
        # Caught here, outside the `finally`, so that one landing there is caught too.
        interrupted = True
    finally:
        watcher.join()
        signal.signal(signal.SIGINT, previous_handler)
    took = time.monotonic() - started
    assert state["sent"], f"the watcher never saw a cache entry while the call ran ({took:.2f} s)"
    assert interrupted, f"the call returned normally, the interrupt sent ({took:.2f} s)"
    assert took < 30
    # Stopped early: the last design (one thread runs the list in order) was never run.
    (last,) = sprag.evaluate(study, slow[-1:], cache_dir=cache, jobs=1)
    assert last["source"] == "simulated", "the interrupted call ran every design"
    # What completed is in the cache: the quick designs are now read from it (some at least).
    answers = sprag.evaluate(study, quick, cache_dir=cache, jobs=2)
    assert len(answers) == len(quick)
    assert any(a["source"] == "cache" for a in answers)


def tiny_study_text() -> str:
    """The bundled study cut to a handful of candidates, no analyses: the main job in seconds."""
    text = replace_key(few_candidates_text(), "robustness_samples", "robustness_samples = 0")
    cut = text.find("\n[uncertainty]")
    return text if cut < 0 else text[:cut] + "\n"


def test_run_is_the_main_job(optimize, tmp_path):
    path = write_study(tmp_path, "tiny.toml", tiny_study_text())
    run_cli(optimize, "check", str(path))
    cache = tmp_path / "cache"
    result = sprag.run(path, out=tmp_path / "py", cache_dir=cache, jobs=2)
    out = Path(result["out_dir"])
    assert out == tmp_path / "py"
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert result["summary"] == summary
    assert any(Path(f).name == "report.html" for f in result["files"])
    # The command line's job on the same study and cache recommends the same design.
    run_cli(optimize, str(path), "--out", str(tmp_path / "cli"), "--cache-dir", str(cache), "--quiet")
    cli = json.loads((tmp_path / "cli" / "summary.json").read_text(encoding="utf-8"))
    assert (cli["recommended"] or {}).get("design") == (summary["recommended"] or {}).get("design")
    # A Study works as the job's input too.
    again = sprag.run(sprag.load_study(path), out=tmp_path / "py2", cache_dir=cache)
    assert again["summary"]["recommended"] == summary["recommended"]
