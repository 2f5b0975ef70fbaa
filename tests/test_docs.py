"""The README and the site's sources, read as a user reads them: the README has at most 200
lines, every file and link it names exists, every command it shows runs (with ``--help``, or
``make -n``), its Python example runs (shrunk) on public names only; every public name is in
the API reference, every demo has a page and every docs/*.csv is rendered on one."""

import ast
import os
import re
import subprocess

import pytest
from support import ROOT

import fdsusp

pytestmark = pytest.mark.serial

README = (ROOT / "README.md").read_text()
#: what the README may name that a checkout does not hold until something runs
MADE = ("results/", ".venv/", "docs/_build/")


def blocks(lang: str) -> list[str]:
    """The fenced code blocks of the README in ``lang``."""
    return re.findall(rf"^```{lang}\n(.*?)^```", README, re.M | re.S)


def slug(heading: str) -> str:
    """GitHub's (and MyST's) anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(path) -> set[str]:
    return {slug(h) for h in re.findall(r"^#+ (.*)$", path.read_text(), re.M)}


def test_readme_is_short():
    assert len(README.splitlines()) <= 200


def test_every_link_leads_somewhere():
    links = re.findall(r"\]\(([^)\s]+)\)", README)
    assert links, "the README links to nothing"
    for link in links:
        if re.match(r"[a-z]+:", link):
            continue
        path, _, anchor = link.partition("#")
        target = ROOT / path
        assert target.exists(), f"README links to {path}, which does not exist"
        if anchor:
            assert anchor in anchors(target), f"README links to a missing anchor: {link}"


def named_paths() -> set[str]:
    """Every path the README names in code (``demos/x.py``, ``docs/model.md``, ...)."""
    code = " ".join(re.findall(r"`([^`\n]+)`", README) + blocks("sh"))
    words = re.findall(r"[\w.\-]+(?:/[\w.\-]+)+/?|\b[\w\-]+\.(?:py|md|csv|json|xdmf)\b", code)
    return {w for w in words if not w.startswith(MADE)}


def test_every_file_named_exists():
    made_by_a_run = {"timeseries.csv", "parameters.json", "fields.xdmf", "rings.xdmf",
                     "fields/", "checkpoint/"}
    for name in named_paths() - made_by_a_run:
        found = (ROOT / name).exists() or any(ROOT.glob(f"*/{name}"))
        assert found, f"the README names {name}, which is not in the checkout"


def commands() -> list[list[str]]:
    """The README's shell commands, a list of words each (comments and mpirun dropped)."""
    out = []
    for block in blocks("sh"):
        for line in block.splitlines():
            words = line.split("#")[0].split()
            if words[:1] == ["mpirun"]:
                words = words[3:]
            if words:
                out.append(words)
    return out


def help_of(words: list[str]) -> list[str]:
    """The command that asks ``words`` for its help: ``--help`` for a script, ``make -n``
    (a dry run: the target exists and its recipe expands) for make."""
    if words[0] == "make":
        return ["make", "-n", "--no-print-directory", words[1]]
    python, script = words[0], words[1]
    assert python.endswith("python") or python.startswith("python"), words
    return [str(ROOT / python) if python.startswith(".venv") else python, script, "--help"]


def test_every_command_runs_with_help(python):
    cmds = commands()
    assert any(c[0] == "make" for c in cmds) and any("demos/" in " ".join(c) for c in cmds)
    demos = set(re.findall(r"^\| `(demos/\w+\.py)`(?!.*no options)", README, re.M))
    asked = {tuple(help_of(c)) for c in cmds} | {(python, d, "--help") for d in demos}
    asked = {tuple(python if w.endswith(".venv/bin/python") and not os.path.exists(w) else w
                   for w in cmd) for cmd in asked}
    env = {**os.environ, "OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}
    procs = {cmd: subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, text=True) for cmd in asked}
    for cmd, proc in procs.items():
        out, _ = proc.communicate(timeout=300)
        assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{out}"
        if cmd[-1] == "--help":
            assert "usage:" in out, f"{' '.join(cmd)} printed no usage:\n{out}"


def test_every_demo_is_in_the_table():
    rows = set(re.findall(r"^\| `demos/(\w+)\.py`", README, re.M))
    assert rows == {p.stem for p in (ROOT / "demos").glob("*.py")}


def test_python_example_uses_public_names():
    (example,) = blocks("python")
    tree = ast.parse(example)
    used = {n.attr for n in ast.walk(tree)
            if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name)
            and n.value.id == "fdsusp"}
    assert used and used <= set(fdsusp.__all__), used - set(fdsusp.__all__)
    assert len(example.splitlines()) <= 10


def test_python_example_runs(python, tmp_path):
    """The README's example, shrunk to ten steps of n = 8, runs and writes its folder."""
    (example,) = blocks("python")
    small = example.replace("n=25, we=0.5, dt=0.01, strain=2.0", "n=8, we=0.5, dt=0.02, "
                            "strain=0.2").replace("until=1.0", "until=0.1")
    assert small.count("n=8") == 1 and "until=0.1" in small, "the example's sizes changed"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get(
        "PYTHONPATH", "")])}
    out = subprocess.run([python, "-c", small], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    rows = (tmp_path / "results" / "api" / "timeseries.csv").read_text().splitlines()
    assert len(rows) == 1 + 1 + 10                 # the header, strain 0, then 0.2 / 0.02 steps
    assert float(rows[-1].split(",")[1]) == pytest.approx(0.2)


def test_the_reference_names_every_public_name():
    api = (ROOT / "docs" / "api.md").read_text()
    documented = set(re.findall(r"^\.\. [\w:]+:: fdsusp\.(\w+)", api, re.M))
    assert documented == set(fdsusp.__all__)


def test_every_table_of_data_is_rendered():
    """Each docs/*.csv is shown by a {csv-rows} directive of some page (not retyped)."""
    pages = " ".join(p.read_text() for p in (ROOT / "docs").rglob("*.md"))
    rendered = set(re.findall(r"^```\{csv-rows\} (\S+)", pages, re.M))
    assert {p.name for p in (ROOT / "docs").glob("*.csv")} <= rendered


def test_every_demo_has_a_page():
    index = (ROOT / "docs" / "index.md").read_text()
    pages = set(re.findall(r"demos/(\w+)>?$", index, re.M))
    assert pages == {p.stem for p in (ROOT / "demos").glob("*.py")}


def site_extension():
    """docs/_ext/fdsusp_docs.py, the extension that writes the demos' pages."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("fdsusp_docs_ext",
                                                  ROOT / "docs" / "_ext" / "fdsusp_docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


DEMO_NAMES = sorted(p.stem for p in (ROOT / "demos").glob("*.py"))


@pytest.mark.parametrize("name", DEMO_NAMES)
def test_demo_page_is_its_literate_script(name):
    """A demo's page opens with its title and its code cells are the whole script: the same
    syntax tree as the file's (the module docstring aside, which the page shows as text)."""
    page = site_extension().demo_page(name)
    assert re.match(r"% generated.*\n\n# \S", page), page[:200]
    code = "\n".join(re.findall(r"^```python\n(.*?)^```", page, re.M | re.S))
    tree = ast.parse((ROOT / "demos" / f"{name}.py").read_text())
    if ast.get_docstring(tree) is not None:
        tree.body = tree.body[1:]
    assert ast.dump(ast.parse(code)) == ast.dump(tree)


@pytest.mark.parametrize("name", [n for n in DEMO_NAMES if n != "tutorial"])
def test_demo_parameters_at_the_top(name):
    """The first statement after a demo's imports is its parameters, and every keyword of its
    default ``Parameters.of(...)`` stands on a line with a comment."""
    source = (ROOT / "demos" / f"{name}.py").read_text()
    lines = source.splitlines()
    body = [s for s in ast.parse(source).body if not (isinstance(s, ast.Expr)
                                                        and isinstance(s.value, ast.Constant))]
    first = next(s for s in body if not isinstance(s, (ast.Import, ast.ImportFrom)))
    assert isinstance(first, ast.Assign), f"{name}: {ast.dump(first)[:80]} after the imports"
    calls = [c for s in body if isinstance(s, ast.Assign) for c in ast.walk(s.value)
             if isinstance(c, ast.Call) and getattr(c.func, "attr", "") == "of"]
    assert calls, f"{name}: no Parameters.of(...) among the parameters"
    for call in calls:
        for kw in call.keywords:
            assert "  # " in lines[kw.value.lineno - 1], f"{name}: {kw.arg} has no comment"
