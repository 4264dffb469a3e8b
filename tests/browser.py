"""Look at the viewer as a person would: headless Chromium and a throwaway JupyterLab.

A test helper (not part of the package): the browser tests import it as ``browser`` (pytest puts
tests/ on the path) and ``benchmarks/viewer.py`` puts tests/ on its path to do the same. Uses the
system's Chromium (``/usr/bin/chromium`` on Debian, or ``RX150LAB_CHROMIUM``) through
Playwright, and never downloads a browser. ``chromium_path()`` is None when there is none.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

from rx150lab.platform_support import detached, stop_detached

__all__ = ["CHROMIUM_ARGS", "chromium_path", "launch_chromium", "jupyterlab", "free_port",
           "open_notebook", "this_python_kernelspec", "SCENE_JS"]

#: Software WebGL (SwiftShader) without a GPU, and no network traffic of the browser's own.
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                 "--disable-quic", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage",
                 "--disable-crash-reporter", "--disable-breakpad"]

#: Page-side helpers: ``rx150labNode(viewer, path)`` finds a scene node without creating it.
SCENE_JS = """
window.rx150labNode = function (viewer, path) {
  let node = viewer.scene_tree;
  for (const name of path.split("/").filter(s => s.length)) {
    node = node.children[name];
    if (node === undefined) return null;
  }
  return node;
};
window.rx150labMatrix = function (viewer, path) {
  const node = window.rx150labNode(viewer, path);
  return node === null ? null : Array.from(node.object.matrix.elements);
};
true;  // (page.evaluate would call a function left as the script's value)
"""


def chromium_path() -> str | None:
    """The Chromium to drive: ``RX150LAB_CHROMIUM``, else /usr/bin/chromium, else on PATH."""
    for candidate in (os.environ.get("RX150LAB_CHROMIUM"), "/usr/bin/chromium",
                      shutil.which("chromium"), shutil.which("chromium-browser")):
        if candidate and Path(candidate).exists():
            return candidate
    return None


@contextlib.contextmanager
def launch_chromium(timeout_s: float = 60.0):
    """A headless Chromium (Playwright Browser); closed, with its processes, on exit."""
    from playwright.sync_api import sync_playwright

    path = chromium_path()
    if path is None:
        raise RuntimeError("no Chromium found: install it (apt-get install chromium) or set "
                           "RX150LAB_CHROMIUM to its path")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=path, headless=True, args=CHROMIUM_ARGS,
                                    timeout=timeout_s * 1000)
        try:
            yield browser
        finally:
            browser.close()


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def this_python_kernelspec(data_dir) -> Path:
    """A "python3" kernelspec under ``data_dir`` that runs this Python (``sys.executable``).

    Point ``JUPYTER_DATA_DIR`` at ``data_dir`` and kernels run in this environment, whatever
    other "python3" kernelspecs the machine has (a global one runs plain ``python`` from PATH,
    which may not have this rx150lab installed).
    """
    spec = Path(data_dir) / "kernels" / "python3"
    spec.mkdir(parents=True, exist_ok=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "Python 3 (ipykernel)", "language": "python"}), encoding="utf-8")
    return Path(data_dir)


@contextlib.contextmanager
def jupyterlab(root_dir, timeout_s: float = 90.0, app: str = "jupyterlab"):
    """A token-less JupyterLab (``app="notebook"``: Notebook 7) on a free 127.0.0.1 port serving
    ``root_dir``; yields its base URL.

    Its own config, runtime and workspace folders (so no old tabs come back) and a kernelspec
    that runs this Python (``this_python_kernelspec``); on exit the server
    and every kernel it started are stopped (the process group, TERM then KILL).
    """
    root = Path(root_dir)
    port = free_port()
    private = Path(tempfile.mkdtemp(prefix="rx150lab-jlab-"))
    env = dict(os.environ, JUPYTER_CONFIG_DIR=str(private / "config"),
               JUPYTER_RUNTIME_DIR=str(private / "runtime"), PYTHONUNBUFFERED="1",
               JUPYTER_DATA_DIR=str(this_python_kernelspec(private / "data")))
    log = open(private / "jupyter.log", "wb")  # noqa: SIM115 (handed to the child)
    # `python -m jupyterlab`, not `jupyter lab`: the latter runs whichever jupyter-lab is first
    # on PATH, which may be another environment's (without this one's widget extensions)
    if app not in ("jupyterlab", "notebook"):
        raise ValueError(f"app must be 'jupyterlab' or 'notebook'; got {app!r}")
    lab = "LabApp" if app == "jupyterlab" else "JupyterNotebookApp"
    cmd = [sys.executable, "-m", app, "--no-browser", "--allow-root", f"--port={port}",
           "--ip=127.0.0.1", "--ServerApp.port_retries=0", "--IdentityProvider.token=",
           "--ServerApp.password=", f"--ServerApp.root_dir={root}",
           "--ServerApp.open_browser=False",
           f"--{lab}.workspaces_dir={private / 'workspaces'}",
           f"--{lab}.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
           f"--{lab}.news_url=None"]
    proc = subprocess.Popen(cmd, cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, **detached())
    url = f"http://127.0.0.1:{port}/"
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            if proc.poll() is not None:
                log_text = (private / "jupyter.log").read_text(encoding="utf-8", errors="replace")
                raise RuntimeError(f"jupyter lab exited with code {proc.returncode}:\n"
                                   f"{log_text[-3000:]}")
            try:
                with urllib.request.urlopen(url + "api/status", timeout=2) as r:
                    json.loads(r.read())
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise RuntimeError(f"jupyter lab did not answer on {url} within "
                                       f"{timeout_s:g} s") from None
                time.sleep(0.2)
        yield url
    finally:
        stop_detached(proc)
        log.close()
        shutil.rmtree(private, ignore_errors=True)


def _kernel_idle(base_url: str, name: str) -> bool:
    """Whether the Jupyter server has a kernel for notebook ``name`` and it is idle."""
    try:
        with urllib.request.urlopen(base_url + "api/sessions", timeout=2) as r:
            sessions = json.loads(r.read())
    except OSError:
        return False
    return any(s.get("path", "").endswith(name) and
               s.get("kernel", {}).get("execution_state") == "idle" for s in sessions)


def open_notebook(page, base_url: str, name: str, timeout_s: float = 90.0,
                  app: str = "jupyterlab") -> None:
    """Open a notebook in JupyterLab (or Notebook 7), wait for its kernel and run all its cells
    (and check that they started: a run-all sent before the kernel is ready does nothing, so it
    is retried)."""
    ms = timeout_s * 1000
    page.goto(f"{base_url}{'lab/tree' if app == 'jupyterlab' else 'notebooks'}/{name}",
              timeout=ms)
    page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=ms)
    deadline = time.monotonic() + timeout_s
    while True:
        dialog = page.query_selector(".jp-Dialog .jp-mod-accept")
        if dialog is not None:  # "Select Kernel" on a first open
            dialog.click()
        if _kernel_idle(base_url, name):
            break
        if time.monotonic() > deadline:
            raise TimeoutError(f"the kernel of {name} did not become idle within {timeout_s:g} s")
        page.wait_for_timeout(200)
    started = "() => document.querySelector('.jp-CodeCell .jp-InputPrompt')" \
              ".textContent.match(/\\[(\\d+|\\*)\\]/) !== null"
    for _attempt in range(5):
        page.click("li.lm-MenuBar-item:has-text('Run')", timeout=ms)
        page.click("li.lm-Menu-item[data-command='runmenu:run-all']", timeout=ms)
        try:
            page.wait_for_function(started, timeout=5000)
            return
        except Exception:  # playwright's TimeoutError: the kernel was not ready after all
            if time.monotonic() > deadline:
                raise
    raise TimeoutError(f"run-all did not start the cells of {name}")
