"""The robot's and the camera's constants are written once, in bus_schemas/robot.py, and imported.

An AST walk over the shipped code (not the tests, which may assert the values) finds every number
given to a name that says what it is (an assignment, a default, a keyword, a command-line option)
and every tuple of numbers; a known constant's value under such a name anywhere but
bus_schemas/robot.py is a second copy. The grasp point spelled ``0.060`` is caught anywhere (it
was written inline: ``local_to_world((0.060, 0.0))``).
"""

from __future__ import annotations

import ast
import io
import math
import re
import tokenize
from collections.abc import Iterable, Sequence
from pathlib import Path

import pytest

from nad.bus_schemas import robot
from tests.helpers.source_tree import REPO, nodes, package_sources

HOME = Path("bus_schemas/robot.py")

# (fact, pattern a name matches, the value) ; names are compared in lower case
FACTS: list[tuple[str, str, float]] = [
    ("GRASP_X", r"grasp", robot.GRASP_X),
    ("BODY_RADIUS", r"radius|robot_r$", robot.BODY_RADIUS),
    ("WHEEL_BASE", r"wheel_base", robot.WHEEL_BASE),
    ("METRES_PER_PULSE", r"pulse", robot.METRES_PER_PULSE),
    ("SPEED_UNIT_MPS", r"speed_unit", robot.SPEED_UNIT_MPS),
    ("MAX_SPEED_UNITS", r"max_speed_units", robot.MAX_SPEED_UNITS),
    ("MAX_WHEEL_SPEED", r"max.*speed", robot.MAX_WHEEL_SPEED),
    ("MAX_WHEEL_SPEED", r"max.*speed", 1.0),  # its old rounding
    ("CAMERA_TILT", r"tilt", robot.CAMERA_TILT),
    ("CAMERA_TILT", r"tilt", math.radians(35)),  # the camera node's old default
    ("CAMERA_TILT", r"tilt", 35.0),
    ("CAMERA_HFOV", r"hfov", robot.CAMERA_HFOV),
    ("CAMERA_HFOV", r"hfov", 60.0),
    ("CAMERA_VFOV", r"vfov", robot.CAMERA_VFOV),
    ("CAMERA_VFOV", r"vfov", 45.0),
    ("CAMERA_HEIGHT", r"height$|--height$", robot.CAMERA_HEIGHT),
    ("CAMERA_FORWARD", r"forward$", robot.CAMERA_FORWARD),
    ("CAMERA_WIDTH", r"width", robot.CAMERA_WIDTH),
    ("CAMERA_HEIGHT_PX", r"height", robot.CAMERA_HEIGHT_PX),
    ("CONTROL_TICK", r"tick$|period|^dt$", robot.CONTROL_TICK),
]


def _number(node: ast.AST) -> float | None:
    """The value of a numeric literal, ``-literal``, ``math.radians(literal)`` or ``a * b``."""
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return float(node.value)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        v = _number(node.operand)
        return None if v is None else -v
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Attribute)
        and node.func.attr == "radians"
        and len(node.args) == 1
    ):
        v = _number(node.args[0])
        return None if v is None else math.radians(v)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult):
        a, b = _number(node.left), _number(node.right)
        return None if a is None or b is None else a * b
    return None


def _named_values(walked: Iterable[ast.AST]) -> list[tuple[int, str, ast.AST]]:
    """(line, name, value) for every value a name is given (``walked``: the tree's nodes)."""
    out: list[tuple[int, str, ast.AST]] = []

    def name_of(target: ast.AST) -> str | None:
        if isinstance(target, ast.Name):
            return target.id
        if isinstance(target, ast.Attribute):
            return target.attr
        return None

    for node in walked:
        if isinstance(node, ast.Assign):
            for target in node.targets:
                if (n := name_of(target)) is not None:
                    out.append((node.lineno, n, node.value))
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            if (n := name_of(node.target)) is not None:
                out.append((node.lineno, n, node.value))
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
            args = node.args
            positional = args.posonlyargs + args.args
            for arg, default in zip(
                positional[len(positional) - len(args.defaults) :], args.defaults, strict=True
            ):
                out.append((node.lineno, arg.arg, default))
            for arg, default in zip(args.kwonlyargs, args.kw_defaults, strict=True):
                if default is not None:
                    out.append((node.lineno, arg.arg, default))
        elif isinstance(node, ast.Call):
            option = next(
                (
                    a.value
                    for a in node.args
                    if isinstance(a, ast.Constant)
                    and isinstance(a.value, str)
                    and a.value.startswith("--")
                ),
                None,
            )
            for kw in node.keywords:
                if kw.arg == "default" and option is not None:
                    out.append((node.lineno, option, kw.value))
                elif kw.arg is not None:
                    out.append((node.lineno, kw.arg, kw.value))
    return out


# Three calibration readings in a row, or one (mm, reading) pair of them, is a copy of the curve.
_CALIBRATION_RUN = [float(v) for _, v in robot.IR_CALIBRATION_MM[2:5]]
_CALIBRATION_PAIRS = [[float(mm), float(v)] for mm, v in robot.IR_CALIBRATION_MM[2:7]]


def _holds_calibration(node: ast.Tuple | ast.List) -> bool:
    values = [_number(e) for e in node.elts]
    if values in _CALIBRATION_PAIRS:
        return True
    n = len(_CALIBRATION_RUN)
    return any(values[i : i + n] == _CALIBRATION_RUN for i in range(len(values) - n + 1))


def copies(source: str, where: str, walked: Sequence[ast.AST] | None = None) -> list[str]:
    """Second copies of a robot constant in ``source``, as readable lines (``walked``: its
    syntax tree's nodes, when they are at hand)."""
    found = []
    if walked is None:
        walked = tuple(ast.walk(ast.parse(source)))
    for line, name, value in _named_values(walked):
        number = _number(value)
        if number is None:
            continue
        for fact, pattern, expected in FACTS:
            if re.search(pattern, name.lower()) and math.isclose(number, expected, rel_tol=1e-9):
                found.append(f"{where}:{line}: {name} = {ast.unparse(value)} is {fact}")
                break
    tokens = tokenize.generate_tokens(io.StringIO(source).readline) if "0.060" in source else ()
    for token in tokens:  # the spelling is looked for only where the text holds it
        if token.type == tokenize.NUMBER and token.string == "0.060":
            found.append(f"{where}:{token.start[0]}: 0.060 is GRASP_X or CAMERA_HEIGHT")
    for node in walked:
        if isinstance(node, ast.Tuple | ast.List) and len(node.elts) == len(robot.IR_ANGLES_DEG):
            values = [_number(e) for e in node.elts]
            if values == list(robot.IR_ANGLES_DEG):
                found.append(f"{where}:{node.lineno}: the IR angles are IR_ANGLES_DEG")
        if isinstance(node, ast.Tuple | ast.List) and _holds_calibration(node):
            found.append(f"{where}:{node.lineno}: the IR calibration is IR_CALIBRATION_MM")
        if (
            isinstance(node, ast.BinOp)
            and _number(node) is not None
            and math.isclose(_number(node), robot.MAX_WHEEL_SPEED)
            and where != str(HOME)
        ):
            found.append(f"{where}:{node.lineno}: {ast.unparse(node)} is MAX_WHEEL_SPEED")
    return found


def test_each_robot_constant_is_written_once_in_bus_schemas_robot():
    found = []
    for path in package_sources():
        rel = path.relative_to(REPO)
        if rel != HOME:
            found += copies(path.read_text(encoding="utf-8"), str(rel), nodes(path))
    assert not found, "import these from bus_schemas.robot instead:\n" + "\n".join(found)


def test_the_home_of_the_constants_holds_them():
    found = copies((REPO / HOME).read_text(), str(HOME))
    for fact in (
        "GRASP_X",
        "BODY_RADIUS",
        "CAMERA_TILT",
        "CAMERA_HFOV",
        "CAMERA_HEIGHT",
        "METRES_PER_PULSE",
        "CONTROL_TICK",
    ):
        assert any(line.endswith(f"is {fact}") for line in found), fact
    assert any("IR_ANGLES_DEG" in line for line in found)
    assert any("IR_CALIBRATION_MM" in line for line in found)


@pytest.mark.parametrize(
    "snippet",
    [
        "GRASP_POINT = 0.060",
        "class C:\n    grasp_x: float = 0.06",
        "def f(tilt=math.radians(35)):\n    pass",
        "p.add_argument('--hfov', type=float, default=60.0)",
        "p.add_argument('--height', type=float, default=0.060)",
        "m = CameraModel.from_fov(160, 120, hfov=math.radians(60.0), vfov=1, cam_height=1, tilt=1)",
        "SENSORS = (90.0, 45.0, 10.0, -10.0, -45.0, -90.0, -180.0, 180.0)",
        "LIMIT = 127 * 0.008",
        "ROBOT_R = 0.035",
        "max_speed: float = 1.0",
        "brick.body.position = body.local_to_world((0.060, 0.0))",
        "CURVE = ((8, 1023), (10, 1000), (20, 450), (30, 275))",
        "CURVE_VALUE = np.array([1023.0, 1000.0, 450.0, 275.0, 190.0])",
        "def on_tick(inputs, fn, period_s: float = 0.045):\n    pass",
        "p.add_argument('--tick', type=float, default=0.045)",
    ],
)
def test_a_second_copy_is_caught(snippet):
    assert copies(snippet, "x.py")
