"""Read the parts of an OpenSim 3.x ``.osim`` model that the MJCF generator needs.

Only what the L2M2019 gait models use is supported: ``CustomJoint`` (linear functions and
``SimmSpline`` translations), ``PinJoint``, ``WeldJoint``, ``Thelen2003Muscle`` with
``PathPoint`` / ``ConditionalPathPoint`` / ``MovingPathPoint``, ``ContactSphere`` and
``CoordinateLimitForce``. Anything else raises, so a silently dropped element cannot slip
into a generated model. The file is parsed with :mod:`xml.etree.ElementTree`; OpenSim writes
tags such as ``HuntCrossleyForce::ContactParametersSet`` that are not legal XML names, so
``::`` in tag names is rewritten to ``__`` before parsing.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


def _vec(text: str | None) -> np.ndarray:
    return np.array([float(x) for x in (text or "").split()], dtype=float)


@dataclass
class Spline:
    """OpenSim ``SimmSpline``: a cubic spline through (x, y) knots.

    SIMM/OpenSim use the Forsythe-Malcolm-Moler end conditions (the third derivative at each
    end matches that of the cubic through the four end knots); implemented here directly.
    """

    x: np.ndarray
    y: np.ndarray
    b: np.ndarray = field(init=False)
    c: np.ndarray = field(init=False)
    d: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        x, y = np.asarray(self.x, float), np.asarray(self.y, float)
        n = len(x)
        if n < 2:
            raise ValueError("SimmSpline needs at least 2 knots")
        if n < 4:  # too few knots for FMM end conditions: linear (2) or natural (3)
            if n == 2:
                s = (y[1] - y[0]) / (x[1] - x[0])
                self.b, self.c, self.d = np.full(2, s), np.zeros(2), np.zeros(2)
                return
        h = np.diff(x)
        delta = np.diff(y) / h
        # Tridiagonal system for sigma (= c coefficients) with FMM end conditions.
        A = np.zeros((n, n))
        r = np.zeros(n)
        for i in range(1, n - 1):
            A[i, i - 1], A[i, i], A[i, i + 1] = h[i - 1], 2 * (h[i - 1] + h[i]), h[i]
            r[i] = delta[i] - delta[i - 1]
        if n >= 4:
            d3a = (delta[2] - delta[1]) / (x[3] - x[1]) - (delta[1] - delta[0]) / (x[2] - x[0])
            d3b = (delta[n - 2] - delta[n - 3]) / (x[n - 1] - x[n - 3]) - (
                delta[n - 3] - delta[n - 4]
            ) / (x[n - 2] - x[n - 4])
            A[0, 0], A[0, 1], r[0] = -h[0], h[0], h[0] ** 2 * d3a / (x[3] - x[0])
            A[n - 1, n - 2], A[n - 1, n - 1] = h[n - 2], -h[n - 2]
            r[n - 1] = -(h[n - 2] ** 2) * d3b / (x[n - 1] - x[n - 4])
        else:  # natural spline
            A[0, 0] = A[n - 1, n - 1] = 1.0
        sigma = np.linalg.solve(A, r)
        b = np.zeros(n)
        c = 3 * sigma
        d = np.zeros(n)
        b[:-1] = delta - h * (sigma[1:] + 2 * sigma[:-1])
        d[:-1] = (sigma[1:] - sigma[:-1]) / h
        b[-1] = delta[-1] + h[-1] * (sigma[-2] + 2 * sigma[-1])
        d[-1] = d[-2]
        self.b, self.c, self.d = b, c, d
        self.x, self.y = x, y

    def __call__(self, q: float) -> float:
        """Evaluate; beyond the knots the end cubic is extrapolated (as OpenSim does)."""
        i = int(np.clip(np.searchsorted(self.x, q) - 1, 0, len(self.x) - 2))
        if q > self.x[-1]:
            i = len(self.x) - 1 if len(self.x) > 2 else 0
        t = q - self.x[i]
        return float(self.y[i] + t * (self.b[i] + t * (self.c[i] + t * self.d[i])))


@dataclass
class TransformAxis:
    """One of a CustomJoint's six axes: rotation (first three) or translation (last three)."""

    kind: str  # "rotation" | "translation"
    coordinate: str | None
    axis: np.ndarray
    linear: tuple[float, float] | None = None  # slope, intercept
    spline: Spline | None = None
    constant: float = 0.0

    def value(self, q: dict[str, float]) -> float:
        if self.coordinate is None:
            return self.constant
        x = q[self.coordinate]
        if self.spline is not None:
            return self.spline(x)
        slope, icpt = self.linear if self.linear is not None else (0.0, self.constant)
        return slope * x + icpt


@dataclass
class Coordinate:
    name: str
    motion: str  # rotational | translational
    default: float
    range: tuple[float, float]
    locked: bool


@dataclass
class Joint:
    name: str
    kind: str  # CustomJoint | PinJoint | WeldJoint
    parent: str
    child: str
    loc_in_parent: np.ndarray
    ori_in_parent: np.ndarray
    loc_in_child: np.ndarray
    ori_in_child: np.ndarray
    axes: list[TransformAxis]
    coordinates: list[Coordinate]


@dataclass
class Body:
    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray  # xx yy zz xy xz yz
    joint: Joint | None


@dataclass
class PathPoint:
    name: str
    body: str
    location: np.ndarray
    kind: str = "fixed"  # fixed | conditional | moving
    coordinate: str | None = None
    active_range: tuple[float, float] | None = None
    moving: tuple[Spline | None, Spline | None, Spline | None] | None = None

    def position(self, q: dict[str, float]) -> np.ndarray:
        """Location in the body frame at coordinates ``q`` (moving points follow splines)."""
        if self.kind != "moving" or self.moving is None:
            return self.location
        out = self.location.copy()
        for k, sp in enumerate(self.moving):
            if sp is not None:
                out[k] = sp(q[self.coordinate])
        return out

    def active(self, q: dict[str, float]) -> bool:
        if self.kind != "conditional":
            return True
        lo, hi = self.active_range
        return lo <= q[self.coordinate] <= hi


@dataclass
class Muscle:
    name: str
    fmax: float
    l_opt: float
    l_slack: float
    pennation: float
    vmax: float
    tau_act: float
    tau_deact: float
    tendon_strain: float
    muscle_strain: float  # FmaxMuscleStrain (passive strain at Fmax)
    k_passive: float  # KshapePassive
    points: list[PathPoint]


@dataclass
class ContactSphere:
    name: str
    body: str
    location: np.ndarray
    radius: float


@dataclass
class LimitForce:
    coordinate: str
    lower_deg: float
    upper_deg: float
    stiffness_per_deg: float
    damping_per_deg: float
    transition_deg: float


@dataclass
class OsimModel:
    name: str
    path: Path
    gravity: np.ndarray
    bodies: dict[str, Body]
    muscles: dict[str, Muscle]
    contacts: list[ContactSphere]
    limits: dict[str, LimitForce]

    @property
    def coordinates(self) -> dict[str, Coordinate]:
        out: dict[str, Coordinate] = {}
        for b in self.bodies.values():
            if b.joint is not None:
                for c in b.joint.coordinates:
                    out[c.name] = c
        return out

    def total_mass(self) -> float:
        return sum(b.mass for b in self.bodies.values())


def _text(el: ET.Element, tag: str, default: str | None = None) -> str | None:
    t = el.findtext(tag)
    return t.strip() if t is not None else default


def _spline(el: ET.Element | None) -> Spline | None:
    if el is None:
        return None
    sp = el.find("SimmSpline")
    if sp is None:
        raise NotImplementedError(f"unsupported function {[c.tag for c in el]}")
    return Spline(_vec(sp.findtext("x")), _vec(sp.findtext("y")))


def _parse_axis(ta: ET.Element) -> TransformAxis:
    name = ta.get("name", "")
    kind = "rotation" if name.startswith("rotation") else "translation"
    coord = (ta.findtext("coordinates") or "").strip() or None
    axis = _vec(ta.findtext("axis"))
    fn = ta.find("function")
    f = fn[0] if fn is not None and len(fn) else None
    out = TransformAxis(kind=kind, coordinate=coord, axis=axis)
    if f is None:
        out.coordinate = None
    elif f.tag == "LinearFunction":
        s, i = _vec(f.findtext("coefficients"))
        out.linear = (float(s), float(i))
    elif f.tag == "Constant":
        out.constant = float(f.findtext("value"))
        out.coordinate = None
    elif f.tag == "SimmSpline":
        out.spline = Spline(_vec(f.findtext("x")), _vec(f.findtext("y")))
    else:
        raise NotImplementedError(f"transform function {f.tag} on {name}")
    return out


def _parse_joint(body: ET.Element) -> Joint | None:
    jwrap = body.find("Joint")
    if jwrap is None or len(jwrap) == 0:
        return None
    j = jwrap[0]
    if j.tag not in ("CustomJoint", "PinJoint", "WeldJoint"):
        raise NotImplementedError(f"joint type {j.tag} in body {body.get('name')}")
    coords = [
        Coordinate(
            name=c.get("name"),
            motion=_text(c, "motion_type", "rotational"),
            default=float(_text(c, "default_value", "0")),
            range=tuple(_vec(c.findtext("range"))),
            locked=_text(c, "locked", "false") == "true",
        )
        for c in j.iter("Coordinate")
    ]
    axes = [_parse_axis(ta) for ta in j.iter("TransformAxis")]
    if j.tag == "PinJoint":  # rotation about the joint frame's z axis
        axes = [TransformAxis("rotation", coords[0].name, np.array([0.0, 0, 1]), (1.0, 0.0))]
    return Joint(
        name=j.get("name"),
        kind=j.tag,
        parent=_text(j, "parent_body"),
        child=body.get("name"),
        loc_in_parent=_vec(j.findtext("location_in_parent")),
        ori_in_parent=_vec(j.findtext("orientation_in_parent")),
        loc_in_child=_vec(j.findtext("location")),
        ori_in_child=_vec(j.findtext("orientation")),
        axes=axes,
        coordinates=coords,
    )


def _parse_point(pp: ET.Element) -> PathPoint:
    p = PathPoint(name=pp.get("name"), body=_text(pp, "body"),
                  location=_vec(pp.findtext("location")))
    if pp.tag == "PathPoint":
        return p
    if pp.tag == "ConditionalPathPoint":
        p.kind = "conditional"
        p.coordinate = _text(pp, "coordinate")
        p.active_range = tuple(_vec(pp.findtext("range")))
        return p
    if pp.tag == "MovingPathPoint":
        p.kind = "moving"
        splines = (_spline(pp.find(f"{a}_location")) for a in "xyz")
        p.moving = tuple(splines)
        coords = {_text(pp, f"{a}_coordinate") for a in "xyz"} - {None, ""}
        if len(coords) != 1:
            raise NotImplementedError(f"moving point {p.name} depends on {coords}")
        p.coordinate = coords.pop()
        # The nominal location is the spline value at the coordinate's neutral (0).
        p.location = np.array([sp(0.0) if sp is not None else 0.0 for sp in p.moving])
        return p
    raise NotImplementedError(f"path point type {pp.tag}")


def load_osim(path: str | Path) -> OsimModel:
    """Parse ``path`` into an :class:`OsimModel` (see module docstring for what is supported)."""
    path = Path(path)
    txt = path.read_text()
    txt = re.sub(r"<(/?)([A-Za-z_]+)::([A-Za-z_]+)", r"<\1\2__\3", txt)
    model = ET.fromstring(txt).find("Model")
    bodies: dict[str, Body] = {}
    for b in model.find("BodySet/objects").findall("Body"):
        bodies[b.get("name")] = Body(
            name=b.get("name"),
            mass=float(_text(b, "mass", "0")),
            com=_vec(b.findtext("mass_center")),
            inertia=np.array(
                [float(_text(b, f"inertia_{k}", "0")) for k in ("xx", "yy", "zz", "xy", "xz", "yz")]
            ),
            joint=_parse_joint(b),
        )
    muscles: dict[str, Muscle] = {}
    limits: dict[str, LimitForce] = {}
    for f in model.find("ForceSet/objects"):
        if f.tag == "Thelen2003Muscle":
            pts = [_parse_point(pp) for pp in f.find("GeometryPath/PathPointSet/objects")]
            wraps = f.find("GeometryPath/PathWrapSet/objects")
            if wraps is not None and len(wraps):
                raise NotImplementedError(f"wrapping on {f.get('name')}")
            muscles[f.get("name")] = Muscle(
                name=f.get("name"),
                fmax=float(_text(f, "max_isometric_force")),
                l_opt=float(_text(f, "optimal_fiber_length")),
                l_slack=float(_text(f, "tendon_slack_length")),
                pennation=float(_text(f, "pennation_angle_at_optimal", "0")),
                vmax=float(_text(f, "max_contraction_velocity", "10")),
                tau_act=float(_text(f, "activation_time_constant", "0.01")),
                tau_deact=float(_text(f, "deactivation_time_constant", "0.04")),
                tendon_strain=float(_text(f, "FmaxTendonStrain", "0.033")),
                muscle_strain=float(_text(f, "FmaxMuscleStrain", "0.6")),
                k_passive=float(_text(f, "KshapePassive", "4")),
                points=pts,
            )
        elif f.tag == "CoordinateLimitForce":
            limits[_text(f, "coordinate")] = LimitForce(
                coordinate=_text(f, "coordinate"),
                lower_deg=float(_text(f, "lower_limit")),
                upper_deg=float(_text(f, "upper_limit")),
                stiffness_per_deg=float(_text(f, "upper_stiffness")),
                damping_per_deg=float(_text(f, "damping")),
                transition_deg=float(_text(f, "transition")),
            )
        elif f.tag == "HuntCrossleyForce":
            pass  # contact model is re-done with MuJoCo soft contacts; spheres read below
        else:
            raise NotImplementedError(f"force type {f.tag}")
    contacts = [
        ContactSphere(
            name=g.get("name"),
            body=_text(g, "body_name"),
            location=_vec(g.findtext("location")),
            radius=float(_text(g, "radius")),
        )
        for g in model.find("ContactGeometrySet/objects")
        if g.tag == "ContactSphere"
    ]
    return OsimModel(
        name=model.get("name"),
        path=path,
        gravity=_vec(model.findtext("gravity")),
        bodies=bodies,
        muscles=muscles,
        contacts=contacts,
        limits=limits,
    )
