"""The README and the user guide: their Python examples run, their tables parse."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs" / "guide").glob("*.md"))]
BLOCK = re.compile(r"```python\n(.*?)```", re.S)
# The optional modules a page's examples import, by page.
NEEDS = {"scale": ("distributed", "zarr")}
# Pages whose examples start a local cluster of worker processes.
SLOW = {"scale"}


@pytest.mark.parametrize("page", [pytest.param(p, marks=pytest.mark.slow) if p.stem in SLOW else p
                                  for p in PAGES], ids=[p.stem for p in PAGES])
def test_python_examples_run(page, tmp_path, monkeypatch):
    from conftest import optional

    for module in NEEDS.get(page.stem, ()):
        optional(module)
    blocks = BLOCK.findall(page.read_text())
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, f"{page.name} example", "exec"), namespace)  # noqa: S102


def _tables(text: str):
    """Markdown tables as lists of rows; a row is split on pipes not escaped by a backslash."""
    table: list[list[str]] = []
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            table.append([cell.strip() for cell in re.split(r"(?<!\\)\|", line.strip())[1:-1]])
        elif table:
            yield table
            table = []


@pytest.mark.parametrize("page", PAGES, ids=[p.stem for p in PAGES])
def test_tables_have_one_width(page):
    for table in _tables(page.read_text()):
        widths = {len(row) for row in table}
        assert len(widths) == 1, f"{page.name}: a table with rows of {sorted(widths)} cells: {table[0]}"
        assert set(table[1][0]) <= set("-: "), f"{page.name}: no header separator in {table[0]}"


def test_the_api_reference_lists_every_public_name():
    import ase_sph

    listed = set(re.findall(r"^   (\w+)$", (ROOT / "docs" / "api.rst").read_text(), re.M))
    assert listed == set(ase_sph.__all__) - {"__version__"}
