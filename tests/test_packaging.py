"""The README's set-up commands and the CI entry point stay in step.

The commands are compared by what they do, not as text: each is run by bash
with every program replaced by a stub that records its call (the program,
whether it is the virtual environment's, its arguments, its folder and the
``SKGRU_*`` and ``SCIPY_*`` variables it sees), and the records are compared.
Nothing is installed and nothing is run for real.
"""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import skgru

ROOT = Path(__file__).resolve().parents[1]

# ------------------------------------------------------- running commands on stubs

# A stand-in for python, python3, pip and skgru: it records its call as one JSON
# line, and ``-m venv DIR`` makes DIR a virtual environment of stand-ins.
_STUB = """#!{python}
import json, os, sys

WHERE = {where!r}
args = sys.argv[1:]
root = os.environ["STUB_ROOT"]
call = {{
    "program": os.path.basename(sys.argv[0]), "where": WHERE, "args": args,
    "cwd": os.path.relpath(os.getcwd(), root),
    "env": {{k: v for k, v in os.environ.items() if k.startswith(("SKGRU_", "SCIPY_"))}},
}}
with open(os.environ["STUB_LOG"], "a") as log:
    log.write(json.dumps(call) + "\\n")
if args[:2] == ["-m", "venv"]:
    venv = os.path.abspath(args[2])
    bin_dir = os.path.join(venv, "bin")
    os.makedirs(bin_dir, exist_ok=True)
    source = open(__file__).read().replace(repr(WHERE), repr(os.path.relpath(venv, root)), 1)
    for name in ("python", "python3", "pip", "skgru"):
        path = os.path.join(bin_dir, name)
        with open(path, "w") as f:
            f.write(source)
        os.chmod(path, 0o755)
    with open(os.path.join(bin_dir, "activate"), "w") as f:
        f.write(f'export VIRTUAL_ENV="{{venv}}"\\nexport PATH="{{bin_dir}}:$PATH"\\n')
"""

# Any other command (bash, ruff, ...) is recorded by bash itself, and not run.
_NOT_FOUND = """command_not_found_handle() {{
    {python} -c 'import json, os, sys
with open(os.environ["STUB_LOG"], "a") as log:
    log.write(json.dumps({{"program": sys.argv[1], "where": "other", "args": sys.argv[2:],
                          "cwd": os.path.relpath(os.getcwd(), os.environ["STUB_ROOT"]),
                          "env": {{}}}}) + "\\n")' "$@"
}}
"""


def _run_on_stubs(tmp_path, argv, cwd):
    """Run ``argv`` (a bash command line) in ``cwd`` on stubs; return its calls in order."""
    stubs = tmp_path / "stubs"
    stubs.mkdir()
    for name in ("python", "python3"):
        path = stubs / name
        path.write_text(_STUB.format(python=sys.executable, where="system"))
        path.chmod(0o755)
    # The one real program the scripts need.
    os.symlink(shutil.which("dirname"), stubs / "dirname")
    handler = tmp_path / "not_found.sh"
    handler.write_text(_NOT_FOUND.format(python=sys.executable))
    log = tmp_path / "calls.jsonl"
    env = {
        "PATH": str(stubs),
        "BASH_ENV": str(handler),
        "HOME": str(tmp_path),
        "STUB_LOG": str(log),
        "STUB_ROOT": str(cwd),
    }
    result = subprocess.run(
        ["/bin/bash", *argv], cwd=cwd, env=env, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return [json.loads(line) for line in log.read_text().splitlines()]


def _readme_commands():
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```bash\n(.+?)\n```", text, re.DOTALL)


def _readme_command(word):
    """The README's one bash block that holds ``word``."""
    [command] = [c for c in _readme_commands() if word in c]
    return command


def _run_readme_command(tmp_path, word):
    folder = tmp_path / "project"
    folder.mkdir()
    return _run_on_stubs(tmp_path, ["-c", _readme_command(word)], folder)


@pytest.fixture(scope="module")
def ci_calls(tmp_path_factory):
    """The calls of ``.ci/run``, run in a copy of ``.ci/``."""
    tmp_path = tmp_path_factory.mktemp("ci")
    project = tmp_path / "project"
    shutil.copytree(ROOT / ".ci", project / ".ci")
    return _run_on_stubs(tmp_path, [str(project / ".ci" / "run")], project)


@pytest.fixture(scope="module")
def readme_test_calls(tmp_path_factory):
    """The calls of the README's test command."""
    return _run_readme_command(tmp_path_factory.mktemp("readme-test"), "pytest")


def _is_venv(call):
    return call["args"][:2] == ["-m", "venv"]


def _is_pytest(call):
    return call["args"][:2] == ["-m", "pytest"]


def _pip_installs(calls):
    return [c["args"][3:] for c in calls if c["args"][:3] == ["-m", "pip", "install"]]


# --------------------------------------------------------------- CI and the README


def test_readme_has_one_test_command_and_one_main_job():
    commands = _readme_commands()
    assert len([c for c in commands if "pytest" in c]) == 1
    assert len([c for c in commands if "skgru reproduce" in c]) == 1


def _makes(ci_call, readme_call):
    """The same program, environment, arguments and folder; CI may set more variables."""
    keys = ("program", "where", "args", "cwd")
    return {k: ci_call[k] for k in keys} == {k: readme_call[k] for k in keys} and readme_call[
        "env"
    ].items() <= ci_call["env"].items()


def test_ci_makes_every_call_of_the_readme_test_command_in_order(ci_calls, readme_test_calls):
    assert any(_is_pytest(c) for c in readme_test_calls)
    remaining = iter(ci_calls)
    for call in readme_test_calls:
        assert any(_makes(c, call) for c in remaining), (
            f"CI does not make the README's call {call}, in the README's order; CI's calls: "
            f"{ci_calls}"
        )


def test_ci_creates_one_virtual_environment_and_works_in_it(ci_calls):
    venvs = [i for i, c in enumerate(ci_calls) if _is_venv(c)]
    assert len(venvs) == 1, ci_calls
    later = [c for c in ci_calls[venvs[0] + 1 :] if c["where"] != "other"]
    assert later and all(c["where"] == ".venv" for c in later), later


def test_ci_installs_a_pinned_torch_before_the_project(ci_calls):
    # torch's CPU build goes in first, so that installing skgru pulls no CUDA build.
    installs = _pip_installs(ci_calls)
    torch = [i for i, args in enumerate(installs) if any(a.startswith("torch==") for a in args)]
    project = [i for i, args in enumerate(installs) if any(a.startswith(".") for a in args)]
    assert torch and project and max(torch) < min(project), installs


def test_ci_turns_missing_data_into_failures(ci_calls):
    tests = [c for c in ci_calls if _is_pytest(c)]
    assert tests and all(c["env"].get("SKGRU_REQUIRE_DATA") == "1" for c in tests), tests


def test_readme_main_job_installs_skgru_then_runs_skgru_reproduce(tmp_path):
    from skgru.cli import build_parser

    calls = _run_readme_command(tmp_path, "skgru reproduce")
    assert _is_venv(calls[0])
    assert any(a.startswith(".") for a in _pip_installs(calls)[-1])
    last = calls[-1]
    assert last["program"] == "skgru" and last["where"] == ".venv", calls
    # The command line is one that `skgru reproduce` accepts.
    assert build_parser().parse_args(last["args"]).command == "reproduce"


def test_readme_installs_extras_that_exist():
    tomllib = pytest.importorskip("tomllib")
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    named = re.findall(r'"\.\[([\w,-]+)\]"', (ROOT / "README.md").read_text())
    assert named
    for group in named:
        assert set(group.split(",")) <= set(extras), group


def test_version_is_exposed():
    assert re.fullmatch(r"\d+\.\d+\.\d+", skgru.__version__)
