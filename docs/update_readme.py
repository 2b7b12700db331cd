"""Regenerates every measured table and figure in README.md and docs/*.md, so that no number there is
edited by hand. Each block stands between `<!-- BEGIN GENERATED name -->` and
`<!-- END GENERATED name -->`, exactly once across those files (it may live on any of them):

    scenes, pipe blend_scenes/figures.py: docs/scenes/*.png, the scene table and the pipe table
    paper        blend_scenes/paper_table.py: the paper's figures beside the analogs of its scenes
    goals        blend_scenes/goals.py: the quality goals per scene and variant, met or missed
    certify      blend_scenes/certify_table.py: certified interpolation, errors and cost
    jitter       blend_scenes/jitter_table.py: a jitter check over animated_lights, certified or not
    oracle       blend_scenes/oracle_table.py: certified 1D sampling against the deviation oracle
    certificate_goals  blend_scenes/certificate_goals.py: the certificate's goals on their worst scenes
    eevee        blend_scenes/eevee_comparison.py: textured_8lights beside EEVEE's render, and its caption
    bench        bench/results.json, as the last `python3 build.py bench` wrote it (timings are not
                 re-measured here: the benchmark wants the machine to itself)
    bench_summary  the same, each goal's worst scene of the family
    farm         bench/farm_results.json, as the last `.venv/bin/python bench/farm.py` wrote it

    .venv/bin/python docs/update_readme.py [NAME ...]     (python3 build.py docs runs it)

Only files whose text changes are written, so a run on a clean tree leaves it clean.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def documents() -> list[Path]:
    """The pages a generated block may live on."""
    return [README, *sorted((ROOT / "docs").glob("*.md"))]


# Blender's own log lines ("00:00.386  blend  | Read blend: ...") are not part of a table.
BLENDER_LOG = re.compile(r"^\d\d:\d\d\.\d{3}\s")


def run(script: str, *args: str) -> str:
    """A script's output (a path), or a module's (a dotted name, run with -m)."""
    command = [sys.executable, str(ROOT / script)] if script.endswith(".py") else [sys.executable, "-m", script]
    done = subprocess.run([*command, *args], capture_output=True, text=True, cwd=ROOT)
    if done.returncode != 0:
        raise SystemExit(f"update_readme: {script} failed:\n{done.stderr[-3000:]}")
    return "\n".join(line for line in done.stdout.splitlines() if not BLENDER_LOG.match(line)).strip()


def measured(module: str, results: str, how: str, render: str = "readme_markdown") -> str:
    """A results file that a measuring script wrote (not re-measured here: timings want the machine to
    themselves), as that script's readme_markdown renders it."""
    import importlib
    import json

    path = ROOT / "bench" / results
    if not path.is_file():
        raise SystemExit(f"update_readme: bench/{results} is missing: run {how} first")
    return getattr(importlib.import_module(module), render)(json.loads(path.read_text())).strip()


_figures = []


def figures(part: int) -> str:
    """blend_scenes/figures.py prints the scene table, a blank line, then the pipe table; run it once."""
    if not _figures:
        _figures.extend(block.strip() for block in run("blend_scenes/figures.py").split("\n\n"))
    return _figures[part]


GENERATORS = {
    "scenes": lambda: figures(0),
    "pipe": lambda: figures(1),
    "paper": lambda: run("blend_scenes.paper_table"),
    "goals": lambda: run("blend_scenes/goals.py"),
    "certify": lambda: run("blend_scenes/certify_table.py"),
    "jitter": lambda: run("blend_scenes/jitter_table.py"),
    "oracle": lambda: run("blend_scenes/oracle_table.py"),
    "certificate_goals": lambda: run("blend_scenes/certificate_goals.py"),
    "eevee": lambda: run("blend_scenes/eevee_comparison.py"),
    "bench": lambda: measured("bench.run", "results.json", "python3 build.py bench"),
    "bench_summary": lambda: measured("bench.run", "results.json", "python3 build.py bench", "summary_markdown"),
    "farm": lambda: measured("bench.farm", "farm_results.json", ".venv/bin/python bench/farm.py"),
}


def markers(name: str) -> tuple[str, str]:
    return f"<!-- BEGIN GENERATED {name} -->", f"<!-- END GENERATED {name} -->"


def page_of(name: str, texts: dict[Path, str]) -> Path:
    """The one page that holds the block; a block found twice, or nowhere, is refused by name."""
    begin, end = markers(name)
    holders = [path for path, text in texts.items() if begin in text or end in text]
    found = sum(texts[path].count(begin) for path in holders), sum(texts[path].count(end) for path in holders)
    if len(holders) != 1 or found != (1, 1):
        where = ", ".join(str(path.relative_to(ROOT)) for path in holders) or "no page"
        raise SystemExit(f"update_readme: block '{name}' needs exactly one {begin} ... {end} across README.md and "
                         f"docs/*.md (found in {where})")
    return holders[0]


def block_body(text: str, name: str) -> str:
    begin, end = markers(name)
    return text.split(begin)[1].split(end)[0].strip("\n")


def replace_block(text: str, name: str, body: str) -> str:
    begin, end = markers(name)
    head, rest = text.split(begin)
    _, tail = rest.split(end)
    return f"{head}{begin}\n{body}\n{end}{tail}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("names", nargs="*", choices=[[], *GENERATORS], default=[])
    args = parser.parse_args(argv)
    texts = {path: path.read_text() for path in documents()}
    original = dict(texts)
    for name in args.names or GENERATORS:
        page = page_of(name, texts)
        print(f"update_readme: {name} ({page.relative_to(ROOT)})", flush=True)
        texts[page] = replace_block(texts[page], name, GENERATORS[name]())
    for path, text in texts.items():
        if text != original[path]:
            path.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
