"""The README's set-up commands and the CI entry point stay in step."""

import re
from pathlib import Path

import skgru

ROOT = Path(__file__).resolve().parents[1]


def _readme_commands():
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```bash\n(.+?)\n```", text)


def test_ci_runs_exactly_the_readme_test_command():
    commands = _readme_commands()
    test_commands = [c for c in commands if "pytest" in c]
    assert len(test_commands) == 1
    ci_lines = (ROOT / ".ci" / "run").read_text().splitlines()
    assert test_commands[0] in ci_lines
    # torch's CPU build is installed before it, and missing data fails CI.
    assert ci_lines.index("python -m pip install -q torch==2.13.0") < ci_lines.index(
        test_commands[0]
    )
    assert "export SKGRU_REQUIRE_DATA=1" in ci_lines


def test_readme_main_job_runs_skgru_reproduce():
    main_jobs = [c for c in _readme_commands() if "skgru reproduce" in c]
    assert len(main_jobs) == 1


def test_version_is_exposed():
    assert re.fullmatch(r"\d+\.\d+\.\d+", skgru.__version__)
