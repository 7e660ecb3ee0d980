"""The README and --help stay honest: the CI runs the README's test line, every command teaches."""

from __future__ import annotations

import subprocess
from pathlib import Path

from typer.main import get_command
from typer.testing import CliRunner

from colearn_cli.cli.main import app

ROOT = Path(__file__).resolve().parents[1]


def readme_command_lines() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = text.split("```bash", 1)[1].split("```", 1)[0]
    return [l for l in block.strip().splitlines() if l.strip()]


def test_readme_starts_with_the_install_and_test_lines():
    lines = readme_command_lines()
    assert len(lines) == 2
    assert "colearn simulate" in lines[0]
    assert lines[1].endswith("pytest")


def test_ci_runs_the_readme_test_line_verbatim():
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert readme_command_lines()[1] in ci


def test_every_command_has_help_with_an_example():
    group = get_command(app)
    runner = CliRunner()
    missing = []

    def walk(cmd, path):
        subs = getattr(cmd, "commands", None)
        if subs:
            for name, sub in subs.items():
                walk(sub, path + [name])
            return
        res = runner.invoke(app, path + ["--help"])
        if res.exit_code != 0 or "Example" not in res.output:
            missing.append(" ".join(path))

    walk(group, [])
    assert not missing, f"commands without help or an Example: {missing}"


# --- the docs stand alone: every link and path resolves inside the repository -----------------

import re  # noqa: E402

DOC_FILES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))] + [
    p for p in (ROOT / "ARCHITECTURE.md", ROOT / "CONTRIBUTING.md") if p.exists()
]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
#: a path outside the repository: absolute into a machine's folders, climbing out of it, or
#: into the folders beside it where the project was written (the thesis' text, the team's notes)
OUTSIDE = re.compile(
    r"(?<![\w.:/])/(?:tmp|work|home|usr|opt|root|Users|var|mnt)/[^\s`)]*|\.\./[^\s`)]+"
    r"|(?<![\w/.-])(?:seeds|shared)/[^\s`)]+"
)
#: the repository's own folders (a path into one of them must exist; outputs and a lab's own
#: files, like report/summary.md or protocols/hardware/mylab.toml, are not checked)
OWN = "colearn_cli|tests|bench|db|docs|studies|core|worlds|store|live|analysis|sweeps|tui|cli|game"
#: a file the docs cite: a path into the repository's folders, or a capitalised page (README.md)
CITED = re.compile(
    rf"(?<![\w/.-])((?:{OWN})/(?:[\w.-]+/)*[\w.-]+\.(?:md|py|toml|sql|png)|[A-Z][A-Z_]+\.md)\b"
)


def _resolves(target: str, doc: Path) -> bool:
    """Inside the repository and there, relative to the page or to the repository's root."""
    path = target.split("#", 1)[0]
    if not path:
        return True  # a link to a heading of the same page
    for base in (doc.parent, ROOT):
        candidate = (base / path).resolve()
        if candidate.is_relative_to(ROOT) and candidate.exists():
            return True
    return False


def doc_problems(doc: Path, text: str) -> list[str]:
    """Every link, path or cited file of one page that does not resolve inside the repository."""
    bad = []
    name = doc.relative_to(ROOT) if doc.is_relative_to(ROOT) else doc.name
    for n, line in enumerate(text.splitlines(), 1):
        for target in LINK.findall(line):
            if re.match(r"^[a-z]+://|^mailto:", target):
                continue
            if not _resolves(target, doc):
                bad.append(f"{name}:{n}: link {target} does not resolve inside the repository")
        for hit in OUTSIDE.findall(line):
            bad.append(f"{name}:{n}: path outside the repository: {hit}")
        for cited in CITED.findall(line):
            if "NAME" in cited or "*" in cited or re.search(r"\bN\b|NNNN", cited):
                continue  # a pattern, not a file (protocols/NAME.toml, db/migrations/NNNN_*.sql)
            if not _resolves(cited, doc) and not any(
                (ROOT / top / cited).exists() for top in ("colearn_cli", "tests")
            ):
                bad.append(f"{name}:{n}: {cited} is not a file of the repository")
    return bad


def test_every_link_and_path_in_the_docs_resolves_inside_the_repository() -> None:
    problems = [p for doc in DOC_FILES for p in doc_problems(doc, doc.read_text("utf-8"))]
    assert not problems, "\n".join(problems)


def test_the_docs_check_catches_what_a_clone_would_not_have() -> None:
    doc = ROOT / "docs" / "example.md"
    method = f"../{SHARED}/{METHOD}"  # spelt in parts: no file of the repository names them
    assert doc_problems(doc, f"The method is `{method}`.") == [
        f"docs/example.md:1: path outside the repository: {method}"
    ]
    assert doc_problems(doc, f"see [the method](../{method})")
    assert doc_problems(doc, "run `/tmp/venv/bin/python bench/x.py`")
    assert doc_problems(doc, f"({METHOD} section 3)")
    assert doc_problems(doc, "the thesis in `seeds/000_6c06255d4edc41ac.txt`")
    assert (
        doc_problems(doc, "see [the worlds](worlds.md#events) and docs/method.md section 3") == []
    )
    assert doc_problems(doc, "[missing](nowhere.md)")


#: the team's notes beside the repository, where the project was written: a clone has none
SHARED = "sha" + "red"
METHOD, DESIGN, STYLE = ("METH" + "OD.md", "DES" + "IGN.md", "STY" + "LE.md")


def test_no_file_of_the_repository_points_at_the_notes_beside_it() -> None:
    # code, comments, protocols and migrations cite docs/method.md and ARCHITECTURE.md
    tracked = subprocess.run(
        ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split("\0")
    needles = (f"../{SHARED}", METHOD, DESIGN, STYLE)
    hits = []
    for name in filter(None, tracked):
        path = ROOT / name
        if not path.is_file():
            continue
        try:
            text = path.read_text("utf-8")
        except UnicodeDecodeError:
            continue  # a picture or another binary file
        for n, line in enumerate(text.splitlines(), 1):
            hits += [f"{name}:{n}: {needle}" for needle in needles if needle in line]
    assert not hits, "\n".join(hits)
