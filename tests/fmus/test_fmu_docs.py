"""docs/fmus/<name>.md documents exactly the variables of each built FMU's modelDescription."""

import pytest

from tests import REPO

DOCS = REPO / "docs" / "fmus"
HEADER = "| name | causality | variability | unit | description | sign convention |"


def documented_variables(path) -> list[tuple[str, str, str, str]]:
    """(name, causality, variability, unit) of every row of the variable table in ``path``."""
    lines = path.read_text(encoding="utf-8").splitlines()
    start = lines.index(HEADER) + 2                 # skip the header and the |---| line
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        assert len(cells) == 6, line
        rows.append(tuple(cells[:4]))
    return rows


def described_variables(md) -> list[tuple[str, str, str, str]]:
    """(name, causality, variability, unit or '-') of every ScalarVariable of a modelDescription."""
    rows = []
    for sv in md.iter("ScalarVariable"):
        real = sv.find("Real")
        rows.append((sv.get("name"), sv.get("causality"), sv.get("variability"),
                     "-" if real is None else real.get("unit")))
    return rows


@pytest.mark.parametrize("name", ["spacecraft", "gimbal_motor", "controller"])
def test_docs_table_agrees_with_model_description(model_descriptions, name):
    documented = documented_variables(DOCS / f"{name}.md")
    described = described_variables(model_descriptions[name])
    assert len(documented) == len({row[0] for row in documented})        # no duplicates
    assert sorted(documented) == sorted(described)
