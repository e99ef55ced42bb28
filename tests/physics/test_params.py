"""The ``quantity`` declarations of the parameter dataclasses: checked when a class is defined."""

from dataclasses import dataclass

import pytest

from cosim.fmi.interfaces import declared_parameters
from cosim.physics.params import REQUIRED, checked_quantities, quantity


def test_a_vector_field_with_fewer_fmu_names_than_elements_fails_at_class_definition():
    with pytest.raises(TypeError, match=r"Vector\.r: fmi has 2 entries for the 3 elements of \(0\.0, 0\.0, 0\.0\)"):
        @checked_quantities
        @dataclass(frozen=True)
        class Vector:
            r: tuple[float, float, float] = quantity((0.0, 0.0, 0.0), "m", "position", ("r_x", "r_y"))


@pytest.mark.parametrize("declaration, problem", [
    (dict(default=(1.0, 2.0), unit=("m", "m", "m"), description="d", fmi=("a", "b")), "unit has 3 entries"),
    (dict(default=(1.0, 2.0), unit="m", description=("d",), fmi=("a", "b")), "description has 1 entries"),
    (dict(default=(1.0, 2.0), unit="m", description="d", fmi="a"), "fmi is the one name 'a' for the 2 elements"),
    (dict(default=1.0, unit="m", description="d", fmi=("a", "b")), "fmi has 2 entries but the default 1.0 is no"),
    (dict(default=REQUIRED, unit="m", description="d", fmi=("a",)), "fmi has 1 entries but the default"),
    (dict(default=1.0, unit=["m"], description="d", fmi="a"), "unit = ['m'] is neither a str nor a tuple"),
])
def test_every_mismatch_names_the_field(declaration, problem):
    with pytest.raises(TypeError, match=r"^Bad\.x: ") as caught:
        @checked_quantities
        @dataclass(frozen=True)
        class Bad:
            x: object = quantity(**declaration)
    assert problem in str(caught.value)


def test_a_matching_declaration_gives_one_parameter_per_element():
    @checked_quantities
    @dataclass(frozen=True)
    class Good:
        r: tuple[float, float] = quantity((1.0, 2.0), ("m", "m/s"), "state", ("r_a", "r_b"))
        s: float = quantity(3.0, "kg", "mass", "s")

    names = [(p.name, p.unit, p.field, p.index) for p in declared_parameters(Good)]
    assert names == [("r_a", "m", "r", 0), ("r_b", "m/s", "r", 1), ("s", "kg", "s", None)]
