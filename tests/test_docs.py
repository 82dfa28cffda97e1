"""The Markdown docs stay true to the code.

* every dotted ``ddmr.…`` name the docs and README show as code resolves (a module, then
  attributes);
* docs/controllers.md's gains tables are what the laws' declarations generate
  (``ddmr.config.laws.write_gains_tables``), and every built-in law has one;
* nothing in the docs, README, sources, tests, benchmarks, examples or CI script points at a
  path outside the repository (the thesis is cited by title, in docs/thesis.md);
* the docs stand alone: the thesis's title, its errata and the tutorial are in docs/, and every
  docs page is reachable from the README.
"""

from __future__ import annotations

import importlib
import importlib.util
import pkgutil
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted((ROOT / "docs").glob("*.md"))
MARKDOWN = DOCS + [ROOT / "README.md"]

_FENCE = re.compile(r"^(```|~~~)[^\n]*\n(.*?)^\1[ \t]*$", re.S | re.M)
_INLINE = re.compile(r"`([^`]+)`")
# a dotted name starting at ddmr, not inside a longer name or a path (src/ddmr.x, my.ddmr.x)
_NAME = re.compile(r"(?<![\w./-])ddmr(?:\.[A-Za-z_]\w*)+(\*)?(?![\w/-])")
_FILE_SUFFIXES = (".md", ".py", ".toml", ".json", ".h5", ".png", ".gif", ".html", ".csv",
                  ".parquet", ".txt")


def code_spans(text: str) -> list[str]:
    """The contents of the fenced code blocks and the inline code spans of Markdown ``text``."""
    blocks = [m.group(2) for m in _FENCE.finditer(text)]
    prose = _FENCE.sub("", text)
    return blocks + [m.group(1) for m in _INLINE.finditer(prose)]


def dotted_names(text: str) -> set[str]:
    """Dotted ``ddmr.`` names in the code of ``text`` (``…*`` kept for a wildcard)."""
    names = set()
    for span in code_spans(text):
        for m in _NAME.finditer(span):
            name = m.group(0)
            if name.endswith(_FILE_SUFFIXES):
                continue
            names.add(name)
    return names


def _import_longest_prefix(parts: list[str]):
    """(module, number of parts it covers) for the longest importable prefix of ``parts``."""
    for i in range(len(parts), 0, -1):
        dotted = ".".join(parts[:i])
        if parts[i - 1] == "__main__":  # importing it would run the CLI
            if importlib.util.find_spec(dotted) is not None:
                return None, i
            continue
        try:
            return importlib.import_module(dotted), i
        except ModuleNotFoundError as exc:
            # only "this module does not exist" means try a shorter prefix; a module that
            # exists but fails to import is a real error
            if exc.name is None or not dotted.startswith(exc.name):
                raise
    raise AssertionError(f"no importable prefix of {'.'.join(parts)}")


def resolve(name: str) -> None:
    """Raise AssertionError unless ``name`` is a module followed by attributes.

    ``name*`` (a wildcard, as in ``ddmr.studies.reproduce.claims_*``) needs the part before
    ``*`` to be the start of some submodule's or attribute's name."""
    from ddmr.config.registry import ENTRY_POINT_GROUP

    if name == ENTRY_POINT_GROUP:  # the entry-point group of plug-ins, not a module
        return
    wildcard = name.endswith("*")
    parts = name.rstrip("*").split(".")
    stem = parts.pop() if wildcard else None
    obj, used = _import_longest_prefix(parts)
    for i, attr in enumerate(parts[used:], start=used):
        where = ".".join(parts[:i])
        assert hasattr(obj, attr), f"{name}: {where} has no attribute {attr!r}"
        obj = getattr(obj, attr)
    if wildcard:
        members = set(dir(obj))
        if hasattr(obj, "__path__"):
            members |= {m.name for m in pkgutil.iter_modules(obj.__path__)}
        assert any(m.startswith(stem) for m in members), (
            f"{name}: nothing in {'.'.join(parts)} starts with {stem!r}")


def test_resolver_itself():
    assert dotted_names("`ddmr.config.loader.load_scenario(x)` and `ddmr run` and "
                        "`src/ddmr/config.py` and ```\nddmr.kernel.loop\n```") == {
        "ddmr.config.loader.load_scenario", "ddmr.kernel.loop"}
    assert dotted_names("`ddmr.studies.reproduce.claims_*`") == {
        "ddmr.studies.reproduce.claims_*"}
    resolve("ddmr.simulate")
    resolve("ddmr.kernel.model.parameters")
    resolve("ddmr.__main__")
    resolve("ddmr.studies.reproduce.claims_*")
    for bad in ("ddmr.no_such_module.x", "ddmr.kernel.loop.no_such_name", "ddmr.control.outer",
                "ddmr.studies.reproduce.nothing_*"):
        with pytest.raises(AssertionError):
            resolve(bad)


@pytest.mark.parametrize("path", MARKDOWN, ids=lambda p: p.name)
def test_dotted_names_resolve(path):
    failures = []
    for name in sorted(dotted_names(path.read_text(encoding="utf-8"))):
        try:
            resolve(name)
        except AssertionError as exc:
            failures.append(str(exc).splitlines()[0])
        except ImportError as exc:
            failures.append(f"{name}: {type(exc).__name__}: {exc}")
    assert not failures, f"{path.name}: stale names:\n" + "\n".join(failures)


_GAINS_OPEN = re.compile(r"<!-- gains: ([^ ]*) -->")
_GAINS_BLOCK = re.compile(r"<!-- gains: ([a-z]+/[A-Za-z0-9_.-]+) -->\n.*?<!-- /gains -->", re.S)


def _all_laws():
    from ddmr.config.registry import inner_laws, outer_laws

    laws = {f"outer/{name}": law for name, law in outer_laws().items()}
    laws.update({f"inner/{name}": law for name, law in inner_laws().items()})
    return laws


def test_gains_tables_up_to_date():
    from ddmr.config.laws import write_gains_tables

    path = ROOT / "docs" / "controllers.md"
    text = path.read_text(encoding="utf-8")
    laws = _all_laws()
    opened = _GAINS_OPEN.findall(text)
    blocks = _GAINS_BLOCK.findall(text)
    assert opened == blocks, "a gains block is malformed (its opening marker must be followed "\
        "by a newline, and it must end with <!-- /gains -->)"
    unknown = [b for b in blocks if b not in laws]
    assert not unknown, f"gains blocks of unknown laws: {unknown}"
    assert len(blocks) == len(set(blocks)), "a law has two gains blocks"
    assert write_gains_tables(text, laws) == text, (
        "docs/controllers.md's gains tables are stale: regenerate them with "
        "ddmr.config.laws.write_gains_tables")


def test_every_builtin_law_has_a_gains_block():
    from ddmr.kernel.laws import builtin_inner_laws, builtin_outer_laws

    text = (ROOT / "docs" / "controllers.md").read_text(encoding="utf-8")
    blocks = set(_GAINS_BLOCK.findall(text))
    missing = [f"outer/{law.name}" for law in builtin_outer_laws()
               if f"outer/{law.name}" not in blocks]
    missing += [f"inner/{law.name}" for law in builtin_inner_laws()
                if f"inner/{law.name}" not in blocks]
    assert not missing, f"docs/controllers.md has no gains block for {missing}"


# spelled in parts so that this file, which is scanned too, does not match itself
_OUTSIDE = (".." + "/", "DESIGN" + ".md", "shared" + "/")


def _repository_text_files():
    files = list(MARKDOWN)
    for top in ("src", "examples", "tests", "benchmarks", ".ci"):
        for path in sorted((ROOT / top).rglob("*")):
            if not path.is_file() or "__pycache__" in path.parts \
                    or any(part.endswith(".egg-info") for part in path.parts):
                continue
            try:
                path.read_text(encoding="utf-8")
            except UnicodeDecodeError:  # binary
                continue
            files.append(path)
    return files


def test_no_references_outside_the_repository():
    hits = []
    for path in _repository_text_files():
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            for needle in _OUTSIDE:
                if needle in line:
                    hits.append(f"{path.relative_to(ROOT)}:{number}: {needle!r}: {line.strip()}")
    assert not hits, "references to paths outside the repository:\n" + "\n".join(hits)


def test_the_scan_catches_an_outside_reference(tmp_path, monkeypatch):
    bad = tmp_path / "bad.md"
    bad.write_text("see the notes in " + "DESIGN" + ".md and " + ".." + "/" + "shared" + "/x\n")
    monkeypatch.setattr(sys.modules[__name__], "MARKDOWN", [bad])
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    with pytest.raises(AssertionError, match="references to paths outside"):
        test_no_references_outside_the_repository()


_THESIS_TITLE = ("Simulation of Motion Control of Differential Drive Mobile Robots Using a "
                 "Global Fast Terminal Sliding Mode Controller with Quick Reaching law "
                 "(GFTSMCQR)")


def test_the_docs_stand_alone():
    thesis = " ".join((ROOT / "docs" / "thesis.md").read_text(encoding="utf-8").split())
    assert _THESIS_TITLE in thesis
    for erratum in ("eq 3.10", "eq 3.53", "eq 4.12", "eq 4.24", "eqs 4.29-4.30", "Table 5.1"):
        assert f"| {erratum} |" in thesis, erratum
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    unlinked = [p.name for p in DOCS if f"docs/{p.name}" not in readme
                and not any(f"docs/{p.name}" in q.read_text(encoding="utf-8") or
                            p.name in q.read_text(encoding="utf-8") for q in DOCS if q != p)]
    assert not unlinked, f"docs pages nothing links to: {unlinked}"
    assert "docs/tutorial.md" in readme and "docs/export.md" in readme
