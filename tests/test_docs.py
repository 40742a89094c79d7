"""The documentation: it builds with warnings as errors, and its code runs.

The Sphinx build runs every gallery example (at the reduced size that
``SKGRU_DOCS_QUICK=1`` selects), so an example that breaks fails here. The
code blocks of the user guide are run too, page by page.

The build works on a copy of ``docs/`` and ``examples/`` in a temporary folder,
so that nothing is written into the source tree.
"""

import ast
import importlib
import inspect
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

for _module in ("sphinx", "numpydoc", "sphinx_gallery", "matplotlib"):
    pytest.importorskip(
        _module, reason=f"building the docs needs {_module} (pip install 'skgru[docs]')"
    )

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
EXAMPLES = ROOT / "examples"
USER_GUIDE = DOCS / "user_guide"

# Generated output that a build in the source tree may have left behind.
_GENERATED = shutil.ignore_patterns(
    "_build", "auto_examples", "generated", "sg_execution_times.rst", "__pycache__", "*.gif"
)


def _mit_walking_file():
    """The MIT file, found as tests/conftest.py finds it, or None."""
    env = os.environ.get("SKGRU_MIT_WALKING")
    path = Path(env) if env else ROOT.parent / "shared" / "data" / "motion.mat"
    return path if path.is_file() else None


def _quick_env(**extra):
    env = dict(os.environ, SKGRU_DOCS_QUICK="1", MPLBACKEND="Agg", **extra)
    mit = _mit_walking_file()
    if mit is not None:
        env["SKGRU_MIT_WALKING"] = str(mit)
    return env


@pytest.fixture(scope="module")
def docs_build(tmp_path_factory):
    """Build the HTML docs once; return the output folder and the log."""
    work = tmp_path_factory.mktemp("docs-build")
    shutil.copytree(DOCS, work / "docs", ignore=_GENERATED)
    shutil.copytree(EXAMPLES, work / "examples", ignore=_GENERATED)
    html = work / "html"
    command = [
        sys.executable,
        "-m",
        "sphinx",
        "-W",
        "--keep-going",
        "-b",
        "html",
        str(work / "docs"),
        str(html),
    ]
    result = subprocess.run(
        command, cwd=work, env=_quick_env(), capture_output=True, text=True, timeout=900
    )
    log = result.stdout + result.stderr
    return {"returncode": result.returncode, "log": log, "html": html, "source": work / "docs"}


def test_docs_build_with_warnings_as_errors(docs_build):
    assert docs_build["returncode"] == 0, (
        "sphinx-build -W failed; the end of its output:\n" + docs_build["log"][-6000:]
    )
    assert "build succeeded" in docs_build["log"]


def test_user_guide_pages_are_built(docs_build):
    pages = sorted(p.stem for p in USER_GUIDE.glob("*.rst"))
    assert {
        "index",
        "data_convention",
        "gru_formulations",
        "next_step",
        "motion_capture",
        "persistence",
        "grid_search",
    } <= set(pages)
    for page in pages:
        assert (docs_build["html"] / "user_guide" / f"{page}.html").is_file(), page
    assert (docs_build["html"] / "index.html").is_file()


def test_distributed_page_is_built_when_present(docs_build):
    index = (docs_build["html"] / "index.html").read_text(encoding="utf-8")
    if (DOCS / "distributed.rst").is_file():
        assert (docs_build["html"] / "distributed.html").is_file()
        assert 'href="distributed.html"' in index
    else:
        assert 'href="distributed.html"' not in index


def _public_names():
    """Every name the public modules export, by module."""
    names = {}
    modules = (
        "skgru",
        "skgru.preprocessing",
        "skgru.datasets",
        "skgru.mocap",
        "skgru.persistence",
        "skgru.recipes",
        "skgru.forecasting",
        "skgru.exceptions",
        "skgru.reproduce",
    )
    for module_name in modules:
        module = importlib.import_module(module_name)
        # A submodule exported by name is documented through its members.
        names[module_name] = [
            n
            for n in module.__all__
            if not n.startswith("__") and not inspect.ismodule(getattr(module, n))
        ]
    return names


def test_api_reference_documents_every_public_name(docs_build):
    html = docs_build["html"]
    api = (html / "api.html").read_text(encoding="utf-8")
    for module_name, names in _public_names().items():
        for name in names:
            if name.isupper():
                # Constants are described on the API page itself.
                assert f'id="{module_name}.{name}"' in api, f"{module_name}.{name}"
                continue
            # Documented under the module it is defined in or exported from.
            pages = list((html / "generated").glob(f"skgru*.{name}.html"))
            assert pages, f"no API page for {module_name}.{name}"

    estimator = (html / "generated" / "skgru.GRUSequenceRegressor.html").read_text(encoding="utf-8")
    for method in ("fit", "predict", "score", "sample", "get_params"):
        assert f'id="skgru.GRUSequenceRegressor.{method}"' in estimator, method
    # numpydoc turned the docstring sections into field lists.
    assert "Parameters" in estimator and "reset_after" in estimator


def test_gallery_examples_ran_and_drew(docs_build):
    html = docs_build["html"]
    scripts = sorted(p.stem for p in EXAMPLES.glob("plot_*.py"))
    assert {
        "plot_memory_task",
        "plot_motion_generation",
        "plot_grid_search",
        "plot_persistence",
    } <= set(scripts)
    index = (html / "auto_examples" / "index.html").read_text(encoding="utf-8")
    for script in scripts:
        page = html / "auto_examples" / f"{script}.html"
        assert page.is_file(), script
        assert f"{script}.html" in index, script
        text = page.read_text(encoding="utf-8")
        # Each example executed and its figures were captured.
        assert re.search(rf'src="\.\./_images/sphx_glr_{script}_\d+\.png"', text), script
        assert "Traceback" not in text, script
    motion = (html / "auto_examples" / "plot_motion_generation.html").read_text(encoding="utf-8")
    assert re.search(r'src="\.\./_images/sphx_glr_plot_motion_generation_\d+\.gif"', motion)
    source = "the MIT walking data" if _mit_walking_file() else "a synthetic walk"
    assert source in motion
    # The y=None scoring trap is shown happening, not only described.
    search = (html / "auto_examples" / "plot_grid_search.html").read_text(encoding="utf-8")
    assert "scores: [nan nan]" in search


# --------------------------------------------------------------- user guide

_CODE_BLOCK = re.compile(r"^\.\. code-block:: python\n((?:[ \t]*\n|(?:   |\t).*\n)+)", re.MULTILINE)

# Pages whose code needs files a user brings (motion.mat, a BVH file) and
# minutes of training; their runnable form is the motion gallery example,
# which the build above runs. Only their imports are run here.
_IMPORTS_ONLY = {"motion_capture", "motion_prediction_benchmark"}


def _python_blocks(page):
    text = page.read_text(encoding="utf-8")
    blocks = []
    for match in _CODE_BLOCK.finditer(text):
        lines = match.group(1).splitlines()
        body = "\n".join(line[3:] if line.startswith("   ") else line for line in lines)
        blocks.append(body.strip("\n") + "\n")
    return blocks


def _imports_of(code):
    tree = ast.parse(code)
    kept = [node for node in tree.body if isinstance(node, (ast.Import, ast.ImportFrom))]
    return ast.unparse(ast.Module(body=kept, type_ignores=[]))


_GUIDE_PAGES = sorted(p.stem for p in USER_GUIDE.glob("*.rst") if p.stem != "index")

# Runs each page's code in a namespace of its own and a folder of its own,
# in one process (so torch is imported once), and reports per page.
_RUNNER = """
import json, os, sys, traceback, warnings
from sklearn.exceptions import ConvergenceWarning

# The guide keeps max_iter small, so short training is expected.
warnings.simplefilter("ignore", ConvergenceWarning)
pages = json.loads(sys.argv[1])
results = {}
for name, code in pages.items():
    folder = os.path.join(os.getcwd(), name)
    os.makedirs(folder)
    os.chdir(folder)
    try:
        exec(compile(code, name + ".rst", "exec"), {"__name__": "__main__"})
        results[name] = None
    except BaseException:
        results[name] = traceback.format_exc()
    os.chdir("..")
with open("results.json", "w") as f:
    json.dump(results, f)
"""


@pytest.fixture(scope="module")
def user_guide_runs(tmp_path_factory):
    """Run the Python code blocks of every user guide page; errors by page."""
    work = tmp_path_factory.mktemp("user-guide")
    pages = {}
    for page in _GUIDE_PAGES:
        blocks = _python_blocks(USER_GUIDE / f"{page}.rst")
        if page in _IMPORTS_ONLY:
            blocks = [_imports_of(block) for block in blocks]
        pages[page] = "\n".join(blocks)
    result = subprocess.run(
        [sys.executable, "-c", _RUNNER, json.dumps(pages)],
        cwd=work,
        env=_quick_env(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-4000:]
    return pages, json.loads((work / "results.json").read_text(encoding="utf-8"))


@pytest.mark.parametrize("page", _GUIDE_PAGES)
def test_user_guide_code_runs(page, user_guide_runs):
    pages, errors = user_guide_runs
    assert pages[page].strip(), f"{page}.rst has no Python code blocks"
    assert errors[page] is None, f"the code of {page}.rst failed:\n{errors[page]}"
