"""The fork server's preload: a library this install lacks is skipped, a module that is there
but fails to import stops the grader with a line naming it (not a sandbox failure per student)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from rx150lab.grading.zygote import PRELOAD, PreloadError, preload


def test_a_missing_library_is_skipped_and_the_rest_loaded():
    assert preload(["json", "no_such_library_xyz", "scipy.no_such_module_xyz"]) == ["json"]


def test_a_module_that_fails_to_import_is_a_preload_error_naming_it(tmp_path, monkeypatch):
    (tmp_path / "zy_raises.py").write_text("raise RuntimeError('half installed')\n")
    (tmp_path / "zy_needs_gone.py").write_text("import rx150lab._checks\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(PreloadError, match=r"^could not import zy_raises: RuntimeError: half "
                                           r"installed\. The installation is broken: reinstall"):
        preload(["json", "zy_raises"])
    with pytest.raises(PreloadError, match=r"^could not import zy_needs_gone: "
                                           r"ModuleNotFoundError: No module named "
                                           r"'rx150lab\._checks'"):
        preload(["zy_needs_gone"])
    with pytest.raises(PreloadError, match=r"could not import rx150lab\.no_such_part"):
        preload(["rx150lab.no_such_part"])   # a part of rx150lab is never optional


def test_this_install_preloads_everything_and_a_broken_one_stops_with_one_line(tmp_path):
    assert preload() == PRELOAD
    (tmp_path / "zy_broken.py").write_text("raise ImportError('gone')\n")
    code = ("import sys; sys.path.insert(0, sys.argv[1]); from rx150lab.grading import zygote; "
            "zygote.PRELOAD.append('zy_broken'); "
            "zygote.main()")
    run = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 1
    assert run.stderr.strip().splitlines() == [
        "rx150lab.grading.zygote: could not import zy_broken: ImportError: gone. The installation "
        "is broken: reinstall rx150lab (pip install rx150lab, or pip install -e . in a checkout) "
        "and grade again"]
