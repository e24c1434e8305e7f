"""The user-facing text: no citation of the project's internal spec, and every pointer into docs/
(a Markdown link, `docs/PAGE.md#anchor` or `docs/PAGE.md, "Section"`) names a page and a section
that exist. A user has the README, docs/ and the help texts, not the spec."""

import re
import unicodedata
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from agglodem.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]
SOURCES = sorted((ROOT / "src" / "agglodem").rglob("*.py"))
EXAMPLES = sorted((ROOT / "examples").glob("*"))

#: [text](target) with a relative target (not http:, mailto:, ...)
MARKDOWN_LINK = re.compile(r"\[[^\]]*\]\((?![a-z]+:)([^)\s]+)\)")
#: docs/PAGE.md#anchor or docs/PAGE.md, "Section" in running text
DOCS_POINTER = re.compile(r"docs/([\w./-]+?\.md)(?:#([\w-]+)|, \"([^\"]+)\")")


def slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    text = heading.strip().lower()
    kept = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in "LN")
    return kept.replace(" ", "-")


def headings(page: Path) -> list[str]:
    """The headings of a Markdown page, outside code blocks, without their #s and backticks."""
    out, fenced = [], False
    for line in page.read_text().splitlines():
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced and re.match(r"#{1,6} ", line):
            out.append(line.lstrip("#").strip().replace("`", ""))
    return out


def command_help(command, path=()) -> dict[str, str]:
    """--help of every command and subcommand of the CLI, by its command line."""
    out = {" ".join(("agglodem", *path)): CliRunner().invoke(main, [*path, "--help"], terminal_width=200).output}
    if isinstance(command, click.Group):
        for name, sub in command.commands.items():
            out.update(command_help(sub, (*path, name)))
    return out


def test_help_texts_and_docs_do_not_cite_the_spec():
    texts = {f"{line} --help": text for line, text in command_help(main).items()}
    texts["agglodem verify --list"] = CliRunner().invoke(main, ["verify", "--list"]).output
    texts.update({str(p.relative_to(ROOT)): p.read_text() for p in PAGES})
    assert len(texts) > 10 and all(texts.values())
    citing = [name for name, text in texts.items() if re.search(r"\bSPEC\b", text)]
    assert not citing, f"user-facing text cites SPEC (point to docs/ instead): {citing}"


def _links(page: Path):
    text = page.read_text()
    for target in MARKDOWN_LINK.findall(text):
        path, _, anchor = target.partition("#")
        yield (page.parent / path if path else page), anchor or None, None
    for name, anchor, section in DOCS_POINTER.findall(text):
        yield DOCS / name, anchor or None, section or None


def _shown(path: Path) -> str:
    return str(path.relative_to(ROOT) if path.is_relative_to(ROOT) else path)


def _problems(files):
    """One line per pointer in `files` to a file or a section that does not exist."""
    problems = []
    for f in files:
        for target, anchor, section in _links(f):
            where = f"{_shown(f)} -> {_shown(target)}"
            if not target.exists():
                problems.append(f"{where}: no such file")
            elif target.suffix == ".md" and anchor and anchor not in {slug(h) for h in headings(target)}:
                problems.append(f"{where}#{anchor}: no such section")
            elif target.suffix == ".md" and section and section not in headings(target):
                problems.append(f'{where}, "{section}": no such section')
    return problems


def test_links_in_the_docs_lead_to_existing_pages_and_sections():
    assert not _problems(PAGES), "\n".join(_problems(PAGES))


def test_pointers_from_the_code_and_examples_lead_to_existing_sections():
    files = [*SOURCES, *(p for p in EXAMPLES if p.suffix in (".py", ".toml"))]
    assert sum(1 for f in files for _ in _links(f)) > 50  # the code does point into docs/
    assert not _problems(files), "\n".join(_problems(files))


@pytest.mark.parametrize("heading, anchor", [
    ("Material and defaults", "material-and-defaults"),
    ("Pictures: ParaView and OVITO", "pictures-paraview-and-ovito"),
    ("Round 10 (session 10): pairs and walls", "round-10-session-10-pairs-and-walls"),
    ("The `lammps-jkr` contact model set", "the-lammps-jkr-contact-model-set"),
])
def test_slug_is_githubs_anchor(heading, anchor):
    assert slug(heading.replace("`", "")) == anchor


def test_a_broken_pointer_is_found(tmp_path):
    page = tmp_path / "page.md"
    page.write_text('see docs/model.md#no-such-section, docs/model.md, "Nowhere" and [x](missing.md)\n')
    found = _problems([page])
    assert len(found) == 3, found
