"""Every "SPEC n" or "SPEC n.m" citation in the repository names a section of docs/spec.md, so that a
reader of the code can follow it. Plain text only: no build needed."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "docs" / "spec.md"
CITING = ["native", "addon", "tests", "bench", "blend_scenes", "docs"]
TEXT_SUFFIXES = {".py", ".cpp", ".h", ".inc", ".md", ".js", ".toml", ".txt", ".cfg", ".sh"}

NUMBER = r"\d+(?:\.\d+)?"
# "SPEC 4.1", "SPEC-7", "SPEC section 7", and lists: "SPEC 1.6, 4", "SPEC 7 and 8".
CITATION = re.compile(rf"\bSPEC(?:[- ]|\s+section\s+)({NUMBER}(?:(?:,\s*|\s+and\s+){NUMBER})*)")
HEADING = re.compile(r"^#{2,3} (\d+(?:\.\d+)?)\.? ", re.MULTILINE)


def spec_sections(text: str) -> set[str]:
    return set(HEADING.findall(text))


def citations(text: str) -> list[str]:
    return [number for group in CITATION.findall(text) for number in re.findall(NUMBER, group)]


def citing_files() -> list[Path]:
    files = [ROOT / "README.md", ROOT / "build.py"]
    for folder in CITING:
        files += [p for p in sorted((ROOT / folder).rglob("*"))
                  if p.suffix in TEXT_SUFFIXES and p.is_file() and "__pycache__" not in p.parts]
    return [p for p in files if p.is_file()]


def test_the_parser_reads_every_form():
    assert citations("see SPEC 4.1, and SPEC-7 dicts (SPEC 1.6, 4; paper 3.4)") == ["4.1", "7", "1.6", "4"]
    assert citations("the figures of SPEC 7 and 8; plain dicts (see SPEC section 7).") == ["7", "8", "7"]
    assert citations("SPEC.md, SPECIAL 3, respect 4") == []


def test_the_spec_numbers_sections_one_to_thirteen():
    sections = spec_sections(SPEC.read_text())
    assert {str(n) for n in range(1, 14)} <= sections
    assert {"1.1", "1.2", "1.3", "1.4", "1.5", "1.6", "4.1"} <= sections


def test_every_citation_names_a_section_of_docs_spec():
    sections = spec_sections(SPEC.read_text())
    cited, missing = 0, []
    for path in citing_files():
        text = path.read_text(errors="replace")
        for number in citations(text):
            cited += 1
            if number not in sections:
                missing.append(f"{path.relative_to(ROOT)}: SPEC {number}")
    assert cited >= 50, f"only {cited} citations found: is the scan looking in the right places?"
    assert not missing, "citations of sections docs/spec.md does not have:\n" + "\n".join(missing)


@pytest.mark.parametrize("missing_section", ["14", "4.9", "2.1"])
def test_a_citation_of_a_missing_section_is_reported(missing_section):
    assert missing_section not in spec_sections(SPEC.read_text())
    assert citations(f"// as SPEC {missing_section} says") == [missing_section]


def test_nothing_cites_outside_the_repository():
    beside_the_clone = "/".join(["..", "shared"])  # spelt so that this file does not match itself
    outside = [str(p.relative_to(ROOT)) for p in citing_files() if beside_the_clone in p.read_text(errors="replace")]
    assert not outside, f"files citing {beside_the_clone}, which a clone does not have: " + ", ".join(outside)
