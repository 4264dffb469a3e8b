# The test suite on every OS a student's laptop or a lab machine runs, on every supported Python.
# Each job runs the README's test command (the line after "<!-- test-command -->"), so the two
# cannot drift apart. Tests of what an OS lacks (pseudo-terminals on Windows, the Linux-only
# grader on macOS and Windows) are skipped there and say why (tests/platform_skips.py); the
# viewer's browser tests are skipped where there is no system Chromium.
name: tests

on:
  push:
  pull_request:

jobs:
  test:
    name: ${{ matrix.os }} / Python ${{ matrix.python }}
    runs-on: ${{ matrix.os }}
    timeout-minutes: 90
    strategy:
      fail-fast: false
      matrix:
        os: [ubuntu-latest, macos-latest, windows-latest]
        python: ["3.10", "3.11", "3.12", "3.13"]
    env:
      CI: "1"
      # the tests' own helper files are read with the platform's default encoding in places;
      # rx150lab itself names UTF-8 wherever it reads or writes text
      PYTHONUTF8: "1"
    defaults:
      run:
        shell: bash
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: ${{ matrix.python }}
      - name: the README's test command
        run: |
          cmd=$(awk '/<!-- test-command -->/{getline; getline; print; exit}' README.md)
          test -n "$cmd" || { echo "no test command in README.md" >&2; exit 1; }
          echo "README test command: $cmd"
          bash -euo pipefail -c "$cmd"
