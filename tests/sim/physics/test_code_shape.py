"""Plant code shape: no function in ``sim/physics`` or ``sim/sitl`` over 80 lines or 12
parameters (DESIGN.md style: pass named structures), checked on the source with ``ast``.

``KNOWN`` lists the functions still over a limit; it may only shrink: a listed function
that now meets the limits fails the test until it is struck off the list."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
PACKAGES = ("sim/physics", "sim/sitl")
MAX_LINES = 80
MAX_PARAMS = 12

# (module path, function name) still over a limit (the plant-kernel refactor's open part)
KNOWN: set[tuple[str, str]] = {
    ("sim/physics/contact/forces.py", "implicit_contact_one"),  # 18 lines, 13 parameters
    ("sim/physics/contact/forces.py", "slip_speed_solve_saturated"),  # 86 lines, 5 parameters
    ("sim/physics/contact/node_step.py", "node_contact_step"),  # 42 lines, 14 parameters
    ("sim/physics/contact/node_step.py", "node_contact_step_kernel"),  # 74 lines, 26 parameters
    (
        "sim/physics/contact/persistence.py",
        "update_sphere_contacts_kernel",
    ),  # 36 lines, 17 parameters
    ("sim/physics/contact/queries.py", "box_polytope_core"),  # 204 lines, 10 parameters
    ("sim/physics/kernels.py", "_contact_force"),  # 28 lines, 15 parameters
    ("sim/physics/kernels.py", "_implicit_module_point"),  # 37 lines, 30 parameters
    ("sim/physics/kernels.py", "_implicit_point"),  # 29 lines, 17 parameters
    ("sim/physics/kernels.py", "_module_feature_forces"),  # 43 lines, 25 parameters
    ("sim/physics/kernels.py", "_module_point_force"),  # 27 lines, 24 parameters
    ("sim/physics/kernels.py", "compute_forces"),  # 100 lines, 48 parameters
    ("sim/physics/kernels.py", "contact_depth"),  # 16 parameters
    ("sim/physics/kernels.py", "contact_implicit"),  # 110 lines, 39 parameters
    ("sim/physics/kernels.py", "contact_points"),  # 158 lines, 37 parameters
    ("sim/physics/kernels.py", "grip_bonds"),  # 46 lines, 19 parameters
    ("sim/physics/kernels.py", "module_attachment"),  # 13 lines, 15 parameters
    ("sim/physics/kernels.py", "segment_tension"),  # 39 lines, 20 parameters
    ("sim/physics/kernels.py", "tree_solve"),  # 130 lines, 22 parameters
    ("sim/physics/steppers.py", "_contact_forces_first"),  # 36 lines, 37 parameters
    ("sim/physics/steppers.py", "_deriv"),  # 34 lines, 50 parameters
    ("sim/physics/steppers.py", "_run_rk4"),  # 88 lines, 44 parameters
    ("sim/physics/steppers.py", "_run_tether_se"),  # 41 lines, 25 parameters
    ("sim/physics/steppers.py", "_tether_kick_pass"),  # 49 lines, 15 parameters
    ("sim/physics/steppers.py", "_tether_se_pass"),  # 68 lines, 22 parameters
    ("sim/physics/steppers.py", "energy_terms"),  # 111 lines, 3 parameters
    ("sim/physics/steppers.py", "run_steps"),  # 157 lines, 6 parameters
    ("sim/sitl/rigid.py", "rk4_steps"),  # 35 lines, 14 parameters
    ("sim/sitl/runner.py", "SitlRun.__init__"),  # 96 lines, 3 parameters
}


def too_big(source: str) -> list[tuple[str, int, int]]:
    """(qualified function name, lines, parameters) of each function over a limit."""
    out: list[tuple[str, int, int]] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                a = child.args
                n_params = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs)
                n_params += (a.vararg is not None) + (a.kwarg is not None)
                if a.args and a.args[0].arg in ("self", "cls"):
                    n_params -= 1
                start = min([child.lineno, *(d.lineno for d in child.decorator_list)])
                lines = (child.end_lineno or child.lineno) - start + 1
                name = prefix + child.name
                if lines > MAX_LINES or n_params > MAX_PARAMS:
                    out.append((name, lines, n_params))
                visit(child, name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(child, prefix + child.name + ".")

    visit(ast.parse(source), "")
    return out


def _scan() -> dict[tuple[str, str], tuple[int, int]]:
    found: dict[tuple[str, str], tuple[int, int]] = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            for name, lines, n in too_big(path.read_text()):
                found[(rel, name)] = (lines, n)
    return found


def test_no_plant_function_over_80_lines_or_12_parameters() -> None:
    found = _scan()
    new = {k: v for k, v in found.items() if k not in KNOWN}
    assert not new, f"functions over {MAX_LINES} lines or {MAX_PARAMS} parameters: {new}"


def test_the_known_list_only_shrinks() -> None:
    fixed = KNOWN - set(_scan())
    assert not fixed, f"these now meet the limits: strike them off KNOWN: {sorted(fixed)}"


def test_the_check_sees_a_long_function_and_a_long_parameter_list() -> None:
    body = "\n".join(f"    x{i} = {i}" for i in range(81))
    params = ", ".join(f"a{i}" for i in range(13))
    src = f"def long():\n{body}\n\ndef wide({params}):\n    pass\n\ndef fine(a, b):\n    pass\n"
    names = {name for name, _, _ in too_big(src)}
    assert names == {"long", "wide"}
