"""The check model: plain data across the boundary, verdicts, and the in-notebook runner."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from rx150lab.check import (
    Check,
    ChecksFailed,
    PlainDataError,
    check,
    close,
    dumps,
    loads,
    pose_reached,
    run_check,
    summary_line,
)
from rx150lab.check import core as check_core
from rx150lab.check.plain import from_plain, to_plain
from rx150lab.kinematics import fk
from rx150lab.model import RX150

# --- plain data ----------------------------------------------------------------------------

plain_leaves = st.one_of(st.none(), st.booleans(), st.integers(-2**62, 2**62),
                         st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=20))
arrays = hnp.arrays(dtype=st.sampled_from([np.float64, np.int64, np.bool_]),
                    shape=hnp.array_shapes(min_dims=0, max_dims=3, max_side=4))


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray):
        return (isinstance(b, np.ndarray) and a.shape == b.shape
                and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    if isinstance(a, (list, tuple)):
        return isinstance(b, list) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return a == b and type(a) is type(b)


@settings(max_examples=200, derandomize=True)
@given(st.recursive(st.one_of(plain_leaves, arrays),
                    lambda inner: st.lists(inner, max_size=4)
                    | st.dictionaries(st.text(max_size=5).filter(lambda k: not k.startswith("__")),
                                      inner, max_size=4),
                    max_leaves=20))
def test_plain_data_round_trips_through_json(value):
    assert _same(value, loads(dumps(value)))


def _nested(depth: int) -> list:
    value: list = [0]
    for _ in range(depth):
        value = [value]
    return value


@pytest.mark.parametrize("value", [object(), lambda: 1, {1: 2}, np.array(["a"]),
                                   {"__ndarray__": 1}, _nested(25)])
def test_values_that_cannot_be_checked_are_refused_by_type(value):
    with pytest.raises(PlainDataError):
        dumps(value)


@settings(max_examples=300, derandomize=True)
@given(st.recursive(st.one_of(st.none(), st.booleans(), st.integers(), st.floats(),
                              st.text(max_size=8)),
                    lambda inner: st.lists(inner, max_size=3)
                    | st.dictionaries(st.sampled_from(["__ndarray__", "dtype", "shape",
                                                       "__float__", "x"]), inner, max_size=4),
                    max_leaves=12))
def test_loads_never_accepts_malformed_data_silently(data):
    # Whatever JSON a hostile process sends, loads returns plain values or PlainDataError.
    try:
        text = json.dumps(data)
    except ValueError:
        return
    try:
        loads(text)
    except PlainDataError:
        pass


_items = st.one_of(st.booleans(), st.integers(-2**62, 2**62), st.floats(allow_nan=False),
                   st.just({"__float__": "nan"}), st.just([1]), st.just("1"))


@settings(max_examples=300, derandomize=True)
@given(st.sampled_from(["float64", "int64", "bool"]), st.lists(_items, max_size=6))
def test_an_array_of_plain_items_is_read_as_item_by_item(dtype, items):
    """Arrays whose items are all of their dtype's plain types are read in one go: the same
    array, or the same refusal, as reading them one by one."""
    from rx150lab.check import plain

    data = {"__ndarray__": items, "dtype": dtype, "shape": [len(items)]}

    def read(fast: bool):
        saved = plain._PLAIN_ITEMS
        plain._PLAIN_ITEMS = saved if fast else {k: set() for k in saved}
        try:
            return plain.from_plain(data)
        except (PlainDataError, TypeError, ValueError, OverflowError) as exc:
            return type(exc)
        finally:
            plain._PLAIN_ITEMS = saved

    fast, slow = read(True), read(False)
    if isinstance(slow, np.ndarray):
        assert isinstance(fast, np.ndarray) and fast.dtype == slow.dtype
        assert np.array_equal(fast, slow, equal_nan=True)
    else:
        assert fast is slow


@settings(max_examples=100, derandomize=True)
@given(hnp.arrays(dtype=st.sampled_from([np.float64, np.int64, np.bool_, np.uint8, np.float32]),
                  shape=hnp.array_shapes(min_dims=1, max_dims=3, min_side=1, max_side=40)))
def test_what_the_grader_sends_in_base64_arrives_as_the_same_array(a):
    """Large arrays the grader sends its sandbox travel as base64 and arrive as the same numbers
    in the same dtypes as the JSON lists would give (a camera frame is one of them)."""
    sent = json.loads(json.dumps(to_plain([a], binary=True)))
    got, = from_plain(sent, binary=True)
    listed, = from_plain(json.loads(json.dumps(to_plain([a]))))
    assert got.dtype == listed.dtype and got.shape == listed.shape
    assert np.array_equal(got, listed, equal_nan=True)
    assert got.flags.writeable


def test_base64_is_read_only_where_the_grader_sent_it():
    """What a student's code sends back is never read as base64: not where the grader reads a
    reply (from_plain without binary), and not malformed where it is allowed."""
    sent = to_plain(np.arange(300.0), binary=True)
    assert sent["encoding"] == "base64"
    with pytest.raises(PlainDataError, match="base64 is not accepted"):
        from_plain(sent)
    with pytest.raises(PlainDataError):
        loads(json.dumps(sent))
    for bad in ({**sent, "dtype": "object"}, {**sent, "shape": [301]}, {**sent, "shape": [-300]},
                {**sent, "__ndarray__": "!!" + sent["__ndarray__"][2:]},
                {**sent, "encoding": "hex"}, {**sent, "extra": 1},
                {**sent, "shape": [10**7, 10**7]}):
        with pytest.raises(PlainDataError):
            from_plain(bad, binary=True)


def test_loads_refuses_nan_literals_and_code():
    with pytest.raises(PlainDataError):
        loads("NaN")
    with pytest.raises(json.JSONDecodeError):
        loads("__import__('os')")


def test_sympy_values_cross_as_numbers_and_symbols_are_refused():
    sympy = pytest.importorskip("sympy")
    q = sympy.Symbol("q")
    assert np.allclose(loads(dumps(sympy.Matrix([[sympy.cos(0), sympy.pi]]))), [[1, math.pi]])
    with pytest.raises(PlainDataError, match="symbols"):
        dumps(sympy.Matrix([[q]]))


# --- verdicts ------------------------------------------------------------------------------


def test_close_says_what_was_expected_and_where_it_differs():
    assert close([1.0, 2.0])([1.0, 2.0 + 1e-9]) is None
    msg = close([1.0, 2.0])([1.0, 2.5])
    assert "expected [1.0, 2.0]" in msg and "index (1,)" in msg
    assert "shape" in close([1.0, 2.0])([1.0])
    assert "finite" in close([1.0])([float("nan")])
    assert "numbers" in close([1.0])("one")


def test_pose_reached_accepts_any_valid_solution_and_refuses_limits():
    q = np.array([0.3, 0.2, -0.4, 0.5, 0.1])
    verify = pose_reached(fk(q))
    assert verify(q) is None
    assert "outside their limits" in verify(q + [0, 0, 0, 3.0, 0])
    assert "cm from the target" in verify(np.zeros(5))
    # the same position with another orientation: a position-only target accepts it
    assert pose_reached(fk(q)[:3, 3])(q) is None
    flipped = q.copy()
    flipped[4] += 0.5
    assert "orientation" in verify(flipped)
    assert pose_reached(fk(q)[:3, 3])(flipped) is None


# --- running checks ------------------------------------------------------------------------


def test_a_check_reports_the_input_the_expectation_and_the_hint():
    c = Check("ticks of 1024", "to_deg", args=(1024,), verify=close(-90.0),
              hint="2048 ticks is 0°")
    r = run_check(c, {"to_deg": lambda t: (t - 2048) * 360 / 4096 * -1})
    assert not r.passed and r.score == 0 and r.max_score == 1
    assert "to_deg(1024)" in r.message and "expected -90.0, got 90.0" in r.message
    assert r.message.endswith("Hint: 2048 ticks is 0°")
    assert run_check(c, {"to_deg": lambda t: (t - 2048) * 360 / 4096}).passed


@pytest.mark.parametrize("namespace, words", [
    ({}, "is not defined"),
    ({"f": 3}, "not a function"),
    ({"f": lambda x: (_ for _ in ()).throw(NotImplementedError)}, "not written yet"),
    ({"f": lambda x: 1 / 0}, "raised ZeroDivisionError"),
    ({"f": lambda x: object()}, "cannot be checked"),
])
def test_broken_answers_fail_with_a_message_not_an_exception(namespace, words):
    r = run_check(Check("f of 1", "f", args=(1,), verify=close(1.0)), namespace)
    assert not r.passed and words in r.message


def test_an_endless_loop_is_stopped_by_the_check_timeout():
    def spin(x):
        while True:
            pass

    r = run_check(Check("spin", "spin", args=(1,), verify=close(1.0), timeout_s=0.2),
                  {"spin": spin})
    assert not r.passed and "longer than 0.2 s" in r.message


def test_a_verify_bug_is_a_failed_check_not_a_crash():
    def broken(value):
        raise RuntimeError("oops")

    r = run_check(Check("x", "f", verify=broken), {"f": lambda: 1})
    assert not r.passed and "could not be checked" in r.message


@pytest.mark.parametrize("kwargs, words", [
    ({"name": ""}, "name"), ({"function": "not a name"}, "Python name"),
    ({"visibility": "secret"}, "visibility"), ({"points": float("nan")}, "points"),
    ({"timeout_s": 0}, "timeout_s"), ({"args": (object(),)}, "cannot be checked"),
])
def test_check_definitions_are_validated(kwargs, words):
    base = {"name": "n", "function": "f", "verify": close(1.0)}
    with pytest.raises((ValueError, TypeError), match=words):
        Check(**{**base, **kwargs})


def test_check_prints_a_public_summary_and_strict_raises(monkeypatch, capsys):
    fake_lab = type("lab", (), {"CHECKS": [
        Check("twice 2", "twice", args=(2,), verify=close(4.0)),
        Check("twice 3", "twice", args=(3,), verify=close(6.0)),
        Check("hidden", "twice", args=(5,), verify=close(10.0), visibility="hidden"),
    ]})
    monkeypatch.setattr("importlib.import_module",
                        lambda name: fake_lab if name == "rx150lab.check.lab98" else None)
    results = check("lab98", {"twice": lambda x: 2 * x})
    assert len(results) == 2  # hidden checks never run in the notebook
    assert capsys.readouterr().out.strip() == summary_line(results)
    assert "2/2 (more checks run at grading)" in summary_line(results)
    check("lab98", {"twice": lambda x: x + 2})
    out = capsys.readouterr().out
    assert "✗ twice 3" in out and "public checks passed: 1/2" in out
    with pytest.raises(ChecksFailed):
        check("lab98", {"twice": lambda x: x + 2}, strict=True)
    monkeypatch.setenv("RX150LAB_GRADING", "1")
    assert check("lab98", {"twice": lambda x: x + 2}, strict=True) == []


@pytest.mark.parametrize("name", ["lab1", "01", "lab01.", "lab01.not a name", 7])
def test_check_names_are_validated(name):
    with pytest.raises(ValueError, match="lab01"):
        check(name, {})


def test_an_unknown_lab_says_so():
    with pytest.raises(ValueError, match="no public checks for lab 97"):
        check("lab97", {})


def test_checks_run_against_the_model_they_claim():
    # a sanity anchor for pose_reached's defaults: the RX150 has five joints
    assert check_core.describe_call(Check("n", "ik", args=([0.2, 0, 0.1],),
                                          verify=close(0.0))) == "ik([0.2, 0, 0.1])"
    assert RX150.n_joints == 5



def _shown_in_full(v) -> str:
    """The message's text for an argument, made from the whole of it."""
    def rounded(x):
        if isinstance(x, float):
            return float(f"{x:.6g}")
        return [rounded(y) for y in x] if isinstance(x, (list, tuple)) else x
    text = repr(rounded(v.tolist() if hasattr(v, "tolist") else v))
    return text if len(text) <= 60 else text[:57] + "..."


@settings(max_examples=150, deadline=None)
@given(st.one_of(
    hnp.arrays(hnp.integer_dtypes() | hnp.floating_dtypes() | hnp.boolean_dtypes(),
               hnp.array_shapes(min_dims=0, max_dims=3, max_side=40)),
    st.recursive(st.floats() | st.integers() | st.text(max_size=3),
                 lambda c: st.lists(c, max_size=40) | st.tuples(c, c), max_leaves=120)))
def test_a_message_shows_an_argument_as_its_whole_text_would_begin(v):
    # only what 60 characters can show is turned into text (a camera frame is a million numbers)
    c = Check("n", "f", args=(v,), verify=close(0.0))   # (its arguments as the check holds them)
    assert check_core.describe_call(c) == f"f({_shown_in_full(c.args[0])})"


def test_a_camera_frame_in_a_message_is_its_first_pixels():
    frame = np.arange(480 * 640 * 3).reshape(480, 640, 3) % 251
    text = check_core.describe_call(Check("n", "find", args=(frame,), verify=close(0.0)))
    assert text == f"find({_shown_in_full(frame)})" == \
        "find([[[0, 1, 2], [3, 4, 5], [6, 7, 8], [9, 10, 11], [12, 13, ...)"

# --- what the docs quote about the checks is what the checks are -------------------------------

def test_the_quoted_check_line_is_lab01s_real_count():
    import re
    from pathlib import Path

    from rx150lab.check import CheckResult, public_checks, summary_line

    root = Path(__file__).resolve().parent.parent
    n = len(public_checks("lab01"))
    passed = [CheckResult(c.name, c.function, True, 1, 1, "passed") for c in public_checks("lab01")]
    line = summary_line(passed)
    assert line == f"public checks passed: {n}/{n} (more checks run at grading)"
    for doc in ("README.md", "docs/instructors.md"):
        text = " ".join((root / doc).read_text(encoding="utf-8").split())
        quoted = re.findall(r"public checks passed: \d+/\d+ \(more checks run at grading\)", text)
        assert quoted and set(quoted) == {line}, (doc, quoted)


def test_the_instructors_table_counts_each_labs_checks_and_points():
    import re
    from pathlib import Path

    from rx150lab.grading.suite import load_suite

    root = Path(__file__).resolve().parent.parent
    rows = re.findall(r"^\| (\d\d) [^|]+\| (\d+) \| (\d+)(?: \((\d+) of them after the due date\)"
                      r"| \((\d+) after the due date\))? \| (\d+) \+ (\d+) \|",
                      (root / "docs/instructors.md").read_text(encoding="utf-8"), re.M)
    assert {r[0] for r in rows} >= {"00", "01", "02", "03", "04", "05"}
    for lab, public, hidden, late_a, late_b, p_public, p_hidden in rows:
        suite = load_suite(lab, root / "grading")
        visible = [c for c in suite.checks if c.visibility == "visible"]
        others = [c for c in suite.checks if c.visibility != "visible"]
        late = sum(c.visibility == "after_due_date" for c in others)
        assert (int(public), int(hidden), int(late_a or late_b or 0)) == \
            (len(visible), len(others), late), lab
        assert (float(p_public), float(p_hidden)) == \
            (sum(c.points for c in visible), sum(c.points for c in others)), lab


def test_the_hardware_guide_calls_each_reading_as_its_signature_allows():
    import inspect
    import re
    from pathlib import Path

    from rx150lab.dynamixel import ServoBus

    text = (Path(__file__).resolve().parent.parent / "docs/hardware.md").read_text(
        encoding="utf-8")
    calls = dict(re.findall(r"`bus\.(read_\w+)\((\w*)\)`", text[:3000]))
    assert {"read_positions", "read_voltage", "read_temperature"} <= set(calls)
    for name, arg in calls.items():
        first = list(inspect.signature(getattr(ServoBus, name)).parameters.values())[1]
        # `read_positions()` needs a default for its servos; `read_voltage(servo)` has none
        assert (first.default is inspect.Parameter.empty) == bool(arg), (name, arg)
    with ServoBus("sim") as bus:   # the guide's way to read several at once
        assert len(bus.sync_read(None, "present_temperature", si=True)) == 5
        assert 0 < bus.read_temperature("waist") < 80


def test_the_viewer_guide_quotes_the_viewer_benchmark():
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    bench = (root / "docs/benchmarks.md").read_text(encoding="utf-8")
    row = re.search(r"^\| notebook widget: [^|]+\| (\d+) \| (\d+) \| ([\d.]+)× \| (\d+) ms", bench,
                    re.M)
    spread = re.search(r"per run: widget (\d+-\d+)", bench)
    assert row and spread
    guide = " ".join((root / "docs/viewer.md").read_text(encoding="utf-8").split())
    _, delivered, ratio, latency = row.groups()
    for quoted in (f"{delivered} frames/s reach the page", f"({spread.group(1)} across runs",
                   f"{ratio}× meshcat-python", f"median {latency} ms"):
        assert quoted in guide, quoted


def test_the_viewer_guide_names_the_jupyter_versions_the_browser_tests_run_on():
    import re
    from importlib.metadata import version
    from pathlib import Path

    guide = (Path(__file__).resolve().parent.parent / "docs/viewer.md").read_text(encoding="utf-8")
    named = re.search(r"JupyterLab 4 \((\d+\.\d+)\) and Notebook 7 \((\d+\.\d+)\)", guide)
    assert named, "the guide names the JupyterLab and Notebook it was tested with"
    installed = tuple(".".join(version(p).split(".")[:2]) for p in ("jupyterlab", "notebook"))
    assert named.groups() == installed   # tests/test_viewer_browser.py runs on these


def test_the_grading_benchmark_is_described_as_it_runs():
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    code = (root / "benchmarks/grading.py").read_text(encoding="utf-8")
    labs = re.search(r'"--labs", nargs="\+", default=(\[[^]]*\])', code).group(1)
    quick = re.search(r"args\.labs, args\.n, args\.runs, args\.baseline_n = "
                      r"\[\"(\d\d)\"\], (\d+), \[(\d+)\]", code).groups()
    assert labs == '["00", "01", "02", "03", "04", "05"]'
    about = " ".join((root / "docs/benchmarks.md").read_text(encoding="utf-8").split())
    assert "class of 100 of every lab, 00 to 05" in about
    assert f"`--quick` is lab {quick[0]} with {quick[1]} submissions and one run" in about
    assert quick[2] == "1" and "a class of {args.n}, rx150lab grade" in code


def test_the_reliability_guide_quotes_the_nan_message_and_every_exit_status(capsys):
    import re
    from pathlib import Path

    from rx150lab.cli import main
    from rx150lab.units import rad_to_ticks

    guide = " ".join((Path(__file__).resolve().parent.parent / "docs/reliability.md")
                     .read_text(encoding="utf-8").split())
    with pytest.raises(ValueError) as info:
        rad_to_ticks(float("nan"))
    assert f"`ValueError: {info.value}`" in guide
    statuses = re.search(r"Exit status: 0 done; (.*?) A table-driven", guide).group(1)
    named = set(re.findall(r"\b(\d{1,3}) (?:a|the|interrupted|could)\b", statuses)) | {"0"}
    try:
        main(["--help"])
    except SystemExit:
        pass
    helped = " ".join(capsys.readouterr().out.split())
    epilog = re.search(r"Exit status: (.*?)RX150LAB_DEBUG", helped).group(1)
    assert named == {"0", "1", "2", "130", "141", "70"}
    assert set(re.findall(r"\b(\d{1,3}) ", epilog)) == named, epilog
