"""Shared test settings and fixtures.

- hypothesis profiles (CI runs more examples, never a deadline);
- how pytest-xdist hands tests out (``--dist loadgroup`` in pyproject.toml: a worker is given
  the next test whenever it has fewer than two to go). ``slow`` tests start first, so that no
  long test is the last one handed out (it would keep one core busy while the other had
  nothing left to do); within each group the collection order is kept. The tests of a module
  that share a module-scoped fixture, and the tests that use one of ``ONE_WORKER_FIXTURES``,
  go to one worker (an ``xdist_group``), so that the fixture is made once, not once per
  worker;
- ``collected_test_ids``: every test this run collected, before ``-m``/``-k`` deselected any
  (test_style checks the docs' citations against it instead of collecting the suite again);
- ``chromium``: one headless Chromium per test process for the browser tests;
- a report, at the end of a run, of the tests that took longer than ``RX150LAB_SLOW_TEST_S``
  seconds (default 5) and are not marked ``slow``: a line to read, never a failure.

Fixtures are per test process: under pytest-xdist each worker has its own.
"""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("dev", max_examples=60, deadline=None)
settings.register_profile("ci", max_examples=200, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") else "dev")

#: A test over this many seconds (setup, call and teardown) that is not marked ``slow`` is named
#: at the end of the run.
SLOW_TEST_S = float(os.environ.get("RX150LAB_SLOW_TEST_S", "5"))

_COLLECTED = pytest.StashKey[frozenset]()


#: Session fixtures whose users should share one worker (a browser start-up each otherwise).
ONE_WORKER_FIXTURES = {"chromium"}


def _group(item) -> str | None:
    """The xdist group of ``item``: the fixture it shares with others on one worker, if any."""
    if item.get_closest_marker("xdist_group") is not None:
        return None   # the test file chose
    defs = getattr(item, "_fixtureinfo", None)
    for name in item.fixturenames:
        if name in ONE_WORKER_FIXTURES:
            return name
        fixturedefs = defs.name2fixturedefs.get(name) if defs is not None else None
        if fixturedefs and fixturedefs[-1].scope == "module":
            return item.nodeid.split("::", 1)[0]
    return None


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    # tryfirst: before -m and -k deselect anything, and before xdist reads the groups
    config.stash[_COLLECTED] = frozenset(item.nodeid for item in items)
    for item in items:
        group = _group(item)
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)   # stable


@pytest.fixture(scope="session")
def collected_test_ids(request) -> frozenset:
    """The node IDs of every test this run collected (before deselection)."""
    return request.config.stash.get(_COLLECTED, frozenset())


@pytest.fixture(scope="session")
def chromium():
    """A headless Chromium (Playwright Browser) for this test process; tests open contexts."""
    from browser import chromium_path, launch_chromium

    if chromium_path() is None:
        pytest.skip("no Chromium installed (/usr/bin/chromium; apt-get install chromium): "
                    "the browser tests need a real browser")
    with launch_chromium() as b:
        yield b


# --- the report of slow tests that are not marked slow -----------------------------------------

#: node ID -> [seconds so far, marked slow]; filled where the reports arrive (the only process,
#: or xdist's controller)
_durations: dict[str, list] = {}


def pytest_runtest_logreport(report):
    entry = _durations.setdefault(report.nodeid, [0.0, "slow" in report.keywords])
    entry[0] += report.duration


def pytest_terminal_summary(terminalreporter, config):
    if os.environ.get("PYTEST_XDIST_WORKER"):
        return
    unmarked = sorted(((d, nodeid) for nodeid, (d, slow) in _durations.items()
                       if not slow and d > SLOW_TEST_S), reverse=True)
    if not unmarked:
        return
    terminalreporter.write_sep("-", f"{len(unmarked)} tests over {SLOW_TEST_S:g} s not marked "
                                    f"slow (mark them @pytest.mark.slow, or make them faster)")
    for d, nodeid in unmarked:
        terminalreporter.write_line(f"{d:7.1f} s  {nodeid}")
