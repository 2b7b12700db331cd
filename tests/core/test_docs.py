"""The documentation holds together: every generated table of docs/update_readme.py is found exactly
once across README.md and docs/*.md, the benchmark's tables are those its committed results give
(so `python3 build.py docs` leaves them as they are), rewriting a block with its own body changes
nothing, and every relative link between the pages reaches a file and heading that exist."""

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def load_update_readme():
    spec = importlib.util.spec_from_file_location("update_readme", ROOT / "docs" / "update_readme.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


update_readme = load_update_readme()
TEXTS = {path: path.read_text() for path in update_readme.documents()}


@pytest.mark.parametrize("name", sorted(update_readme.GENERATORS))
def test_each_generated_block_lives_on_exactly_one_page(name):
    page = update_readme.page_of(name, TEXTS)
    body = update_readme.block_body(TEXTS[page], name)
    assert body.strip(), f"block {name} on {page.name} is empty"
    assert update_readme.replace_block(TEXTS[page], name, body) == TEXTS[page]


def test_a_block_found_twice_or_nowhere_is_refused_by_name():
    begin, end = update_readme.markers("bench")
    twice = {ROOT / "a.md": f"{begin}\nx\n{end}\n", ROOT / "b.md": f"{begin}\ny\n{end}\n"}
    with pytest.raises(SystemExit, match="block 'bench' needs exactly one"):
        update_readme.page_of("bench", twice)
    with pytest.raises(SystemExit, match="found in no page"):
        update_readme.page_of("bench", {ROOT / "a.md": "no markers here"})


@pytest.mark.parametrize("name", ["bench", "farm"])
def test_the_timing_tables_are_those_of_the_committed_results(name):
    page = update_readme.page_of(name, TEXTS)
    assert update_readme.block_body(TEXTS[page], name) == update_readme.GENERATORS[name](), (
        f"the {name} block on {page.name} differs from what its committed results give: "
        f"run `python3 build.py docs {name}`")


def heading_anchor(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces as hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors_of(text: str) -> set[str]:
    return {heading_anchor(h) for h in re.findall(r"^#{1,6} (.+)$", text, re.MULTILINE)}


LINK = re.compile(r"\]\(([^)\s]+)\)")


def test_heading_anchors_follow_githubs_rule():
    assert heading_anchor("7. The core's Python interface") == "7-the-cores-python-interface"
    assert heading_anchor("Farms: SLURM and Flamenco") == "farms-slurm-and-flamenco"
    assert heading_anchor("Debian's Blender 3.4") == "debians-blender-34"


def test_every_relative_link_reaches_a_file_and_heading():
    checked, broken = 0, []
    for page, text in TEXTS.items():
        for target in LINK.findall(text):
            if re.match(r"[a-z]+:", target):
                continue
            path_part, _, anchor = target.partition("#")
            linked = (page.parent / path_part).resolve() if path_part else page
            checked += 1
            if not linked.exists():
                broken.append(f"{page.name}: {target} (no such file)")
            elif anchor and linked.suffix == ".md" and anchor not in anchors_of(linked.read_text()):
                broken.append(f"{page.name}: {target} (no such heading)")
    assert checked >= 30, f"only {checked} links checked"
    assert not broken, "broken links:\n" + "\n".join(broken)
