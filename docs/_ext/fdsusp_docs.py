"""Sphinx helpers of fdsusp's site: tables from the CSV files, the demos' options, demo pages.

- ``{csv-rows} FILE.csv``: a table of selected columns of a CSV file of ``docs/``, or a pivot
  of one column against two others, formatted at build time (the data are never retyped);
- ``{demo-options} demos/NAME.py``: the options of a demo, read from its argparse parser (the
  demo's ``main`` is called with ``parse_args`` intercepted; nothing runs);
- at ``builder-inited``, a page per demo in ``docs/demos/`` (generated, not kept in git) from
  the literate script ``demos/<name>.py``: its comments as text (figures included), its code
  in cells, then its options;
- a name of the public API written with its module path (``fdsusp.run.simulation.Simulation`` in
  a signature) resolves to its top-level spelling (``fdsusp.Simulation``).
"""

import argparse
import ast
import csv
import importlib.util
import math
import re
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import Directive, directives

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent
DEMOS = ROOT / "demos"


# ---------------------------------------------------------------- tables


def table(header: list[str], rows: list[list[str]], literal_first: bool = False) -> nodes.table:
    """A docutils table with one header row; cells are plain text (or code in column 0)."""
    tgroup = nodes.tgroup(cols=len(header))
    for _ in header:
        tgroup += nodes.colspec(colwidth=1)

    def row_of(cells, code=False):
        row = nodes.row()
        for i, text in enumerate(cells):
            entry = nodes.entry()
            para = nodes.paragraph()
            para += nodes.literal(text=text) if code and i == 0 and text else nodes.Text(text)
            entry += para
            row += entry
        return row

    thead = nodes.thead()
    thead += row_of(header)
    tbody = nodes.tbody()
    for cells in rows:
        tbody += row_of(cells, literal_first)
    tgroup += thead
    tgroup += tbody
    out = nodes.table(classes=["fdsusp-table"])
    out += tgroup
    return out


def number(text: str, fmt: str) -> str:
    """``text`` formatted by ``fmt`` (a format spec); blank for nan or empty."""
    if not fmt:
        return text
    try:
        x = float(text)
    except ValueError:
        return text
    if math.isnan(x):
        return ""
    return format(x, fmt)


def cell(row: dict, expr: str) -> str:
    """One cell: ``name[:fmt]``, ``name[:fmt]±name[:fmt]`` (a value and its interval) or
    terms joined by ``&`` (shown as "a, b")."""
    if "&" in expr:
        return ", ".join(filter(None, (cell(row, e) for e in expr.split("&"))))
    parts = []
    for term in expr.split("±"):
        name, _, fmt = term.strip().partition(":")
        if name not in row:
            raise ValueError(f"no column {name!r} (columns: {', '.join(row)})")
        parts.append(number(row[name], fmt))
    return " ± ".join(p for p in parts if p)


class CsvRows(Directive):
    """``{csv-rows} name.csv`` with ``:columns: expr = header; ...``, ``:where: col=value, ...``,
    or ``:pivot: row-exprs | column | value-expr`` (``:header:`` its label template,
    ``:nan:`` the label of a nan column value, ``:status:`` a column whose ``blow-up``
    replaces the value)."""

    required_arguments = 1
    option_spec = {"columns": directives.unchanged, "where": directives.unchanged,
                   "pivot": directives.unchanged, "header": directives.unchanged,
                   "nan": directives.unchanged, "status": directives.unchanged}

    def run(self):
        env = self.state.document.settings.env
        path = DOCS / self.arguments[0]
        env.note_dependency(str(path))
        with open(path, newline="") as f:
            data = list(csv.DictReader(f))
        for cond in filter(None, (c.strip() for c in self.options.get("where", "").split(","))):
            key, _, value = cond.partition("=")
            data = [r for r in data if _same(r[key.strip()], value.strip())]
        if not data:
            raise self.error(f"{path.name}: no rows")
        try:
            if "pivot" in self.options:
                header, rows = self.pivot(data)
            else:
                specs = [s.split("=", 1) for s in self.options["columns"].split(";") if s.strip()]
                header = [h.strip() for _, h in specs]
                rows = [[cell(r, e) for e, _ in specs] for r in data]
        except (ValueError, KeyError) as err:
            raise self.error(f"{path.name}: {err}") from None
        return [table(header, rows)]

    def pivot(self, data):
        row_spec, col, value = (s.strip() for s in self.options["pivot"].split("|"))
        row_specs = [s.split("=", 1) for s in row_spec.split(";")]
        status = self.options.get("status")
        label = self.options.get("header", "{}")
        keys, columns, cells = [], [], {}
        for r in data:
            key = tuple(cell(r, e) for e, _ in row_specs)
            if key not in keys:
                keys.append(key)
            c = r[col]
            if c not in columns:
                columns.append(c)
            cells[key, c] = "blow-up" if status and r[status] == "blow-up" else cell(r, value)

        def name(c):
            return self.options.get("nan", "nan") if c.lower() == "nan" else label.format(c)

        header = [h.strip() for _, h in row_specs] + [name(c) for c in columns]
        return header, [[*k, *(cells.get((k, c), "") for c in columns)] for k in keys]


def _same(a: str, b: str) -> bool:
    """Whether a cell equals ``b``, or one of ``b1|b2|...`` (as numbers where they are)."""
    for want in b.split("|"):
        try:
            if float(a) == float(want):
                return True
        except ValueError:
            if a == want:
                return True
    return False


# ---------------------------------------------------------------- the demos' options


class _Parser(Exception):
    def __init__(self, parser):
        self.parser = parser


_parsers: dict[str, argparse.ArgumentParser] = {}


def demo_parser(name: str) -> argparse.ArgumentParser:
    """The argparse parser of ``demos/<name>.py``: its ``main([])`` up to ``parse_args``."""
    if name not in _parsers:
        spec = importlib.util.spec_from_file_location(f"_fdsusp_demo_{name}", DEMOS / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)

        def intercept(self, *args, **kwargs):
            raise _Parser(self)

        saved = argparse.ArgumentParser.parse_args
        argparse.ArgumentParser.parse_args = intercept
        try:
            module.main([])
        except _Parser as got:
            _parsers[name] = got.parser
        else:
            raise RuntimeError(f"demos/{name}.py: main() parsed no arguments")
        finally:
            argparse.ArgumentParser.parse_args = saved
    return _parsers[name]


def options(parser: argparse.ArgumentParser) -> dict[str, tuple[str, str]]:
    """Option -> (its spelling with the metavar, its help with defaults expanded)."""
    formatter = parser._get_formatter()
    out = {}
    for action in parser._actions:
        if not action.option_strings or action.help == argparse.SUPPRESS:
            continue
        usage = formatter._format_action_invocation(action)
        out[action.option_strings[-1]] = (usage, formatter._expand_help(action) if action.help
                                          else "")
    return out


def parsed_demos() -> list[str]:
    """The demos that take options (every demo with a ``main``)."""
    return [p.stem for p in sorted(DEMOS.glob("*.py")) if "def main(" in p.read_text()]


#: the demos of one disk or more that share the options of the particle runs
PARTICLE_DEMOS = ("single_particle", "two_particles", "six_particles", "ellipse")


def shared() -> tuple[set, set]:
    """(options of every run demo, options every particle demo adds): both from the parsers."""
    run = set(options(demo_parser("startup_shear")))
    particle = set.intersection(*(set(options(demo_parser(d))) for d in PARTICLE_DEMOS))
    return run & particle, particle - run


def _demos_with(key: str) -> list[str]:
    return [d for d in ("startup_shear", *PARTICLE_DEMOS) if key in options(demo_parser(d))]


def varies(key: str) -> bool:
    """Whether the help of a shared option differs between the demos (a default of each)."""
    return len({options(demo_parser(d))[key] for d in _demos_with(key)}) > 1


def general(key: str) -> tuple[str, str]:
    """A shared option as the shared table shows it: its default left to each demo's page
    where the demos differ."""
    usage, text = options(demo_parser(_demos_with(key)[0]))[key]
    if varies(key):
        text = re.sub(r"\s*\((?:default\b[^()]*|[^()]*\d[^()]*)\)$", "", text)
        text += " (the default differs by demo: on each demo's page)"
    return usage, text


class DemoOptions(Directive):
    """``{demo-options} NAME`` (a demo's own options, and the shared ones whose default is its
    own), ``{demo-options} common`` or ``{demo-options} particles`` (the shared sets)."""

    required_arguments = 1

    def run(self):
        name = self.arguments[0]
        common, particle = shared()
        if name in ("common", "particles"):
            order = list(options(demo_parser("single_particle")))
            keys = sorted(common if name == "common" else particle, key=order.index)
            rows = [list(general(k)) for k in keys]
        else:
            source = options(demo_parser(name))
            skip = (common | particle) if name in PARTICLE_DEMOS or name == "startup_shear" \
                else {"--help"}
            rows = [list(source[k]) for k in source
                    if k != "--help" and (k not in skip or varies(k))]
        if not rows:
            return [nodes.paragraph(text="No options of its own.")]
        return [table(["option", "meaning"], rows, True)]


# ---------------------------------------------------------------- demo pages

def literate(text: str) -> str:
    """A literate demo script as MyST Markdown: a ``# +`` ... ``# -`` cell is code; outside
    cells a paragraph of comment lines is Markdown and any other paragraph code. The module
    docstring (the description of ``--help``) is a paragraph of text."""
    lines = text.splitlines()
    tree = ast.parse(text)
    doc = ast.get_docstring(tree, clean=True)
    if doc is not None:
        node = tree.body[0]
        lines[node.lineno - 1:node.end_lineno] = [f"# {ln}".rstrip()
                                                  for ln in plain(doc).splitlines()]
    chunks: list[tuple[str, list[str]]] = []
    cell: list[str] | None = None
    paragraph: list[str] = []

    def add(kind, lines):
        if kind == "code" and chunks and chunks[-1][0] == "code":
            chunks[-1][1].extend(["", *lines])
        elif lines:
            chunks.append((kind, list(lines)))

    def end_paragraph():
        if paragraph:
            prose = all(ln == "#" or ln.startswith("# ") for ln in paragraph)
            add("md" if prose else "code", [ln[2:] for ln in paragraph] if prose else paragraph)
            paragraph.clear()

    for line in lines:
        if cell is not None:
            if line.strip() == "# -":
                add("code", cell)
                cell = None
            else:
                cell.append(line)
        elif line.strip() == "# +":
            end_paragraph()
            cell = []
        elif not line.strip():
            end_paragraph()
        else:
            paragraph.append(line)
    end_paragraph()
    out = []
    for kind, lines in chunks:
        out += (["```python", *lines, "```"] if kind == "code" else lines) + [""]
    return "\n".join(out)


def plain(text: str) -> str:
    """Plain docstring text as Markdown: <, *, $ and backslashes escaped outside code."""
    parts = re.split(r"(``.*?``|`[^`]*`)", text, flags=re.S)
    return "".join(p if i % 2 else re.sub(r"([<*$\\])", r"\\\1", p)
                   for i, p in enumerate(parts))


def demo_page(name: str) -> str:
    """The MyST page of ``demos/<name>.py``: its literate text and code, the source to
    download under the title, and the options from its parser."""
    page = literate((DEMOS / f"{name}.py").read_text())
    title, _, rest = page.partition("\n")
    if not title.startswith("# "):
        raise ValueError(f"demos/{name}.py: a literate demo starts with its title (# # ...)")
    lines = [f"% generated from demos/{name}.py by docs/_ext/fdsusp_docs.py", "", title, "",
             f"`demos/{name}.py` ({{download}}`download <../../demos/{name}.py>`)", rest]
    if name in parsed_demos():
        shared_note = ""
        if name in PARTICLE_DEMOS or name == "startup_shear":
            shared_note = (" It also takes the options every demo has"
                           + (" and those of the particle demos" if name != "startup_shear"
                              else "") + " ([the options](../guide/options.md)).")
        lines += ["## Options", "", "Its own options, and the defaults it sets for the shared "
                  f"ones, from its parser.{shared_note}", "",
                  f"```{{demo-options}} {name}", "```", ""]
    return "\n".join(lines)


def write_demo_pages(app) -> None:
    """docs/demos/<name>.md for every demo (rewritten only when changed)."""
    folder = DOCS / "demos"
    folder.mkdir(exist_ok=True)
    for path in sorted(DEMOS.glob("*.py")):
        page = folder / f"{path.stem}.md"
        text = demo_page(path.stem)
        if not page.exists() or page.read_text() != text:
            page.write_text(text)


# ---------------------------------------------------------------- public names


def public_name(app, env, node, contnode):
    """``fdsusp.<module>.<Name>`` -> the documented ``fdsusp.<Name>`` when Name is public."""
    import fdsusp

    target = node.get("reftarget", "")
    if node.get("refdomain") != "py" or not target.startswith("fdsusp."):
        return None
    name = target.rsplit(".", 1)[-1]
    if name not in fdsusp.__all__ or target == f"fdsusp.{name}":
        return None
    domain = env.get_domain("py")
    return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"],
                               f"fdsusp.{name}", node, contnode)


def plain_bars(app, what, name, obj, options, lines):
    """The docstrings write |x| for a magnitude: not a substitution of reST."""
    lines[:] = [re.sub(r"(?<!\\)\|", r"\\|", ln) for ln in lines]


class Registry(Directive):
    """``{registry} NAME``: the entries of the registry ``fdsusp.NAME`` (a dict of names), a
    row each with the first line of its class's docstring."""

    required_arguments = 1

    def run(self):
        import fdsusp

        registry = getattr(fdsusp, self.arguments[0])
        rows = []
        for key, value in registry.items():
            if isinstance(value, str):
                module, _, attr = value.partition(":")
                value = getattr(importlib.import_module(module if "." in module
                                                        else f"fdsusp.{module}"), attr)
            doc = (value.__doc__ or "").strip().split("\n")[0]
            rows.append([key, doc])
        return [table(["name", "what"], rows, True)]


def setup(app):
    app.add_directive("csv-rows", CsvRows)
    app.add_directive("demo-options", DemoOptions)
    app.connect("builder-inited", write_demo_pages)
    app.add_directive("registry", Registry)
    app.connect("missing-reference", public_name)
    app.connect("autodoc-process-docstring", plain_bars)
    return {"parallel_read_safe": True, "version": "1"}
