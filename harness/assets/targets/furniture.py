"""The two procedural categories, cabinets and tables: a case of boards whose front is divided into
cells holding doors and drawers, the layouts that divide it, and each category's maker."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness.assets.targets.parts import (
    Part,
    Piece,
    _box,
    _cylinder,
    _handle_pieces,
    _HandleStyle,
    _pick,
    _u,
)

_DOOR_RANGE = (1.4, 1.9)
_FLIP_RANGE = (1.3, math.pi / 2)
_DRAWER_RANGE_FRAC = (0.6, 0.9)

# --------------------------------------------------------------------------------------------
# cases: a box of boards whose front is divided into cells holding doors and drawers


@dataclass
class _Leaf:
    kind: str  # drawer | door | double_door | flip_door | open
    hinge: str = "left"


@dataclass
class _Split:
    axis: str  # "y" (children from -y to +y) or "z" (children bottom to top)
    sizes: list[float]
    children: list[_Split | _Leaf]


@dataclass
class _Style:
    board: float
    front: float
    gap: float
    handle: _HandleStyle
    drawer_depth: float
    drawer_wall: float
    shelves: bool


class _CaseBuilder:
    """Builds the boards of one case into the body and its fronts into new parts."""

    def __init__(self, rng: np.random.Generator, style: _Style, body: Part, parts: list[Part]):
        self.rng, self.style, self.body, self.parts = rng, style, body, parts

    def build(
        self,
        x0: float,
        x1: float,
        y0: float,
        y1: float,
        z0: float,
        z1: float,
        layout: _Split | _Leaf,
        *,
        top: bool = True,
        bottom: bool = True,
    ) -> None:
        """A case occupying [x0, x1] x [y0, y1] x [z0, z1], front at x = x0."""
        t = self.style.board
        self.x0, self.xb = x0, x1 - t  # xb: front face of the back board
        add = self.body.pieces.append
        add(Piece(_box((x1 - t, y0, z0), (x1, y1, z1)), "board"))
        add(Piece(_box((x0, y0, z0), (x1 - t, y0 + t, z1)), "board"))
        add(Piece(_box((x0, y1 - t, z0), (x1 - t, y1, z1)), "board"))
        cz0, cz1 = z0, z1
        if bottom:
            add(Piece(_box((x0, y0 + t, z0), (x1 - t, y1 - t, z0 + t)), "board"))
            cz0 = z0 + t
        if top:
            add(Piece(_box((x0, y0 + t, z1 - t), (x1 - t, y1 - t, z1)), "board"))
            cz1 = z1 - t
        self._fill(layout, y0 + t, y1 - t, cz0, cz1)

    def _fill(self, node: _Split | _Leaf, y0: float, y1: float, z0: float, z1: float) -> None:
        if isinstance(node, _Leaf):
            self._leaf(node, y0, y1, z0, z1)
            return
        t = self.style.board
        n = len(node.children)
        lo, hi = (y0, y1) if node.axis == "y" else (z0, z1)
        avail = hi - lo - (n - 1) * t
        sizes = np.asarray(node.sizes, float)
        sizes = sizes / sizes.sum() * avail
        c = lo
        for i, child in enumerate(node.children):
            a, b = c, c + sizes[i]
            if node.axis == "y":
                self._fill(child, a, b, z0, z1)
                if i < n - 1:
                    self.body.pieces.append(Piece(_box((self.x0, b, z0), (self.xb, b + t, z1)), "board"))
            else:
                self._fill(child, y0, y1, a, b)
                if i < n - 1:
                    self.body.pieces.append(Piece(_box((self.x0, y0, b), (self.xb, y1, b + t)), "board"))
            c = b + t

    # -- leaves

    def _leaf(self, leaf: _Leaf, y0: float, y1: float, z0: float, z1: float) -> None:
        g = self.style.gap
        if leaf.kind == "drawer":
            self._drawer(y0, y1, z0, z1)
        elif leaf.kind == "door":
            self._door(y0 + g, y1 - g, z0 + g, z1 - g, leaf.hinge)
        elif leaf.kind == "double_door":
            ym = (y0 + y1) / 2
            self._door(y0 + g, ym - g, z0 + g, z1 - g, "right")
            self._door(ym + g, y1 - g, z0 + g, z1 - g, "left")
        elif leaf.kind == "flip_door":
            self._flip_door(y0 + g, y1 - g, z0 + g, z1 - g)
        if leaf.kind in ("door", "double_door", "open") and self.style.shelves and z1 - z0 > 0.32:
            # A shelf set back behind the door's swept volume (a door never reaches past x0 + front).
            zs = (z0 + z1) / 2 - self.style.board / 2
            xs = self.x0 + self.style.front + 0.02
            self.body.pieces.append(
                Piece(_box((xs, y0, zs), (self.xb, y1, zs + 0.8 * self.style.board)), "board")
            )

    def _door(self, y0: float, y1: float, z0: float, z1: float, hinge: str) -> None:
        st, x0 = self.style, self.x0
        part = Part(kind="door", joint_type="revolute", hinge_side=hinge)
        part.pieces.append(Piece(_box((x0, y0, z0), (x0 + st.front, y1, z1)), "front"))
        # Right hinge (viewer's right, -y edge): the door spans +y from the axis, +z opens it outwards.
        if hinge == "right":
            part.anchor = np.array([x0, y0, z0])
            part.axis = np.array([0.0, 0.0, 1.0])
        else:
            part.anchor = np.array([x0, y1, z0])
            part.axis = np.array([0.0, 0.0, -1.0])
        part.upper = _u(self.rng, *_DOOR_RANGE)
        h, w = z1 - z0, y1 - y0
        hs = st.handle
        inset = min(hs.edge_inset, 0.3 * w)
        cy = y1 - inset if hinge == "right" else y0 + inset
        if hs.kind == "knob":
            length = 0.0
        else:
            length = min(hs.length_door, 0.6 * h)
        frac = self.rng.uniform(0.45, 0.8)
        margin = length / 2 + 0.03
        cz = float(np.clip(z0 + frac * h, z0 + margin, z1 - margin))
        part.pieces += _handle_pieces(hs, x0, cy, cz, "z", length)
        self.parts.append(part)

    def _flip_door(self, y0: float, y1: float, z0: float, z1: float) -> None:
        st, x0 = self.style, self.x0
        part = Part(kind="flip_door", joint_type="revolute", hinge_side="bottom")
        part.pieces.append(Piece(_box((x0, y0, z0), (x0 + st.front, y1, z1)), "front"))
        # About -y, a door standing on its bottom edge tips its top edge towards -x.
        part.anchor = np.array([x0, (y0 + y1) / 2, z0])
        part.axis = np.array([0.0, -1.0, 0.0])
        part.upper = _u(self.rng, *_FLIP_RANGE)
        hs = st.handle
        length = 0.0 if hs.kind == "knob" else min(hs.length_drawer, 0.6 * (y1 - y0))
        cz = z1 - max(hs.edge_inset, hs.knob_radius + 0.015)
        part.pieces += _handle_pieces(hs, x0, (y0 + y1) / 2, cz, "y", length)
        self.parts.append(part)

    def _drawer(self, y0: float, y1: float, z0: float, z1: float) -> None:
        st, x0, g = self.style, self.x0, self.style.gap
        part = Part(kind="drawer", joint_type="prismatic", axis=np.array([-1.0, 0.0, 0.0]))
        fy0, fy1, fz0, fz1 = y0 + g, y1 - g, z0 + g, z1 - g
        part.pieces.append(Piece(_box((x0, fy0, fz0), (x0 + st.front, fy1, fz1)), "front"))
        # The box: bottom, two sides and a back behind the front, clear of the opening on all sides.
        bx0 = x0 + st.front - 0.001
        avail = self.xb - 0.01 - bx0
        depth = max(0.1, st.drawer_depth * avail)
        bx1 = bx0 + depth
        by0, by1 = fy0 + 0.004, fy1 - 0.004
        bz0 = fz0 + 0.003
        bz1 = bz0 + self.rng.uniform(0.65, 0.9) * (fz1 - 0.003 - bz0)
        w = st.drawer_wall
        part.pieces.append(Piece(_box((bx0, by0, bz0), (bx1, by1, bz0 + w)), "box"))
        part.pieces.append(Piece(_box((bx0, by0, bz0 + w), (bx1, by0 + w, bz1)), "box"))
        part.pieces.append(Piece(_box((bx0, by1 - w, bz0 + w), (bx1, by1, bz1)), "box"))
        part.pieces.append(Piece(_box((bx1 - w, by0 + w, bz0 + w), (bx1, by1 - w, bz1)), "box"))
        part.anchor = np.array([x0, (fy0 + fy1) / 2, (fz0 + fz1) / 2])
        part.upper = _u(self.rng, *_DRAWER_RANGE_FRAC) * depth
        hs = st.handle
        fw, fh = fy1 - fy0, fz1 - fz0
        cy, cz = (fy0 + fy1) / 2, (fz0 + fz1) / 2
        if fh > 0.25:  # tall drawers carry their handle in the upper part
            cz = fz1 - min(0.3 * fh, 0.1)
        if hs.kind == "knob":
            ys = [cy - fw / 4, cy + fw / 4] if fw > 0.5 else [cy]
            for yk in ys:
                part.pieces += _handle_pieces(hs, x0, yk, cz, "y", 0.0)
        else:
            part.pieces += _handle_pieces(hs, x0, cy, cz, "y", min(hs.length_drawer, 0.6 * fw))
        self.parts.append(part)


def _draw_style(rng: np.random.Generator, *, drawer_depth: tuple[float, float]) -> _Style:
    return _Style(
        board=_u(rng, 0.015, 0.02),
        front=_u(rng, 0.015, 0.022),
        gap=_u(rng, 0.003, 0.005),
        handle=_HandleStyle.draw(rng),
        drawer_depth=_u(rng, *drawer_depth),
        drawer_wall=0.01,
        shelves=bool(rng.random() < 0.6),
    )


# --------------------------------------------------------------------------------------------
# layouts


def _equalish(rng: np.random.Generator, n: int, spread: float = 0.15) -> list[float]:
    return list(1.0 + rng.uniform(-spread, spread, size=n))


def _doors_leaf(rng: np.random.Generator, width: float, *, outer: str | None = None) -> _Leaf:
    """One door or a double door for an opening of ``width``; ``outer`` forces the hinge side."""
    if width > 0.5 and (width > 0.75 or rng.random() < 0.6):
        return _Leaf("double_door")
    return _Leaf("door", hinge=outer or _pick(rng, ("left", "right")))


def _drawer_row(rng: np.random.Generator, width: float) -> _Split | _Leaf:
    n = 1
    if width > 0.55 and rng.random() < 0.5:
        n = 2
    if width > 0.85 and rng.random() < 0.3:
        n = 3
    if n == 1:
        return _Leaf("drawer")
    return _Split("y", _equalish(rng, n, 0.05), [_Leaf("drawer") for _ in range(n)])


def _cabinet_layout(rng: np.random.Generator, iw: float, ih: float) -> tuple[str, _Split | _Leaf]:
    """A layout template for an opening area of inner width ``iw`` and inner height ``ih``."""
    options = ["dresser", "doors", "kitchen", "nightstand"]
    weights = [0.25, 0.25, 0.25, 0.15]
    if iw > 0.6 and ih > 0.45:
        options.append("columns")
        weights.append(0.2)
    if ih > 0.45:
        options.append("flip")
        weights.append(0.15)
    kind = _pick(rng, options, weights)
    if kind == "dresser":
        n = int(np.clip(round(ih / _u(rng, 0.15, 0.25)), 1, 5))
        grad = _u(rng, 0.0, 0.35)
        sizes = [1.0 + grad * (n - 1 - i) / max(1, n - 1) for i in range(n)]
        rows = [
            _drawer_row(rng, iw) if i == n - 1 or rng.random() < 0.3 else _Leaf("drawer") for i in range(n)
        ]
        return kind, _Split("z", sizes, rows) if n > 1 else rows[0]
    if kind == "doors":
        if ih > 0.7 and rng.random() < 0.4:
            return kind, _Split("z", _equalish(rng, 2), [_doors_leaf(rng, iw), _doors_leaf(rng, iw)])
        if iw > 0.7 and rng.random() < 0.5:
            return kind, _Split("y", [1, 1], [_Leaf("door", "right"), _Leaf("door", "left")])
        return kind, _doors_leaf(rng, iw)
    if kind == "kitchen":
        top = min(_u(rng, 0.12, 0.2), 0.4 * ih)
        return kind, _Split("z", [ih - top, top], [_doors_leaf(rng, iw), _drawer_row(rng, iw)])
    if kind == "nightstand":
        top = min(_u(rng, 0.12, 0.2), 0.45 * ih)
        lower = _pick(rng, (_Leaf("door", _pick(rng, ("left", "right"))), _Leaf("drawer"), _Leaf("open")))
        if ih - top < 0.2 and lower.kind == "door":
            lower = _Leaf("drawer")
        return kind, _Split("z", [ih - top, top], [lower, _Leaf("drawer")])
    if kind == "columns":
        f = _u(rng, 0.4, 0.6)
        n = int(np.clip(round(ih / _u(rng, 0.15, 0.25)), 2, 4))
        stack = _Split("z", _equalish(rng, n, 0.1), [_Leaf("drawer") for _ in range(n)])
        if rng.random() < 0.5:
            return kind, _Split("y", [f, 1 - f], [_Leaf("door", "right"), stack])
        return kind, _Split("y", [f, 1 - f], [stack, _Leaf("door", "left")])
    # flip: a flip-down door above doors or drawers
    top = min(_u(rng, 0.18, 0.4), 0.5 * ih)
    lower = _doors_leaf(rng, iw) if rng.random() < 0.5 else _drawer_row(rng, iw)
    return kind, _Split("z", [ih - top, top], [lower, _Leaf("flip_door")])


# --------------------------------------------------------------------------------------------
# categories


def _make_cabinet(rng: np.random.Generator) -> tuple[list[Part], str, dict[str, float]]:
    width, depth, height = _u(rng, 0.45, 1.0), _u(rng, 0.35, 0.55), _u(rng, 0.4, 1.0)
    style = _draw_style(rng, drawer_depth=(0.8, 0.97))
    body = Part(kind="body")
    parts: list[Part] = [body]
    x_front, x_back = -depth / 2, depth / 2
    y0, y1 = -width / 2, width / 2
    base = _pick(rng, ("none", "plinth", "feet"), [0.3, 0.45, 0.25])
    zp = 0.0
    if base == "plinth":
        zp = _u(rng, 0.04, 0.1)
        recess = _u(rng, 0.02, 0.05)
        plinth = _box((x_front + recess, y0 + 0.01, 0.0), (x_back - 0.01, y1 - 0.01, zp))
        body.pieces.append(Piece(plinth, "plinth"))
    elif base == "feet":
        zp = _u(rng, 0.03, 0.1)
        r = _u(rng, 0.015, 0.025)
        for fx in (x_front + r + 0.01, x_back - r - 0.01):
            for fy in (y0 + r + 0.01, y1 - r - 0.01):
                body.pieces.append(Piece(_cylinder((fx, fy, 0.0), (fx, fy, zp), r, 16), "foot"))
    z_top = height
    counter = rng.random() < 0.35
    x_case = x_front
    if counter:
        tc = _u(rng, 0.02, 0.035)
        overhang = _u(rng, 0.0, 0.015)
        z_top = height - tc
        x_case = x_front + overhang
        body.pieces.append(Piece(_box((x_front, y0, z_top), (x_back, y1, height)), "top"))
    t = style.board
    iw, ih = width - 2 * t, (z_top - zp) - 2 * t
    layout_name, layout = _cabinet_layout(rng, iw, ih)
    _CaseBuilder(rng, style, body, parts).build(x_case, x_back, y0, y1, zp, z_top, layout)
    dims = {"width": width, "depth": depth, "height": height, "plinth": zp}
    return parts, layout_name, dims


def _make_table(rng: np.random.Generator) -> tuple[list[Part], str, dict[str, float]]:
    width, depth, height = _u(rng, 0.8, 1.3), _u(rng, 0.5, 0.8), _u(rng, 0.55, 0.8)
    style = _draw_style(rng, drawer_depth=(0.6, 0.95))
    body = Part(kind="body")
    parts: list[Part] = [body]
    tt = _u(rng, 0.025, 0.04)
    ls = _u(rng, 0.04, 0.065)
    li = _u(rng, 0.0, 0.015)  # top overhang past the legs (less than the handle protrusion)
    z_under = height - tt
    body.pieces.append(Piece(_box((-depth / 2, -width / 2, z_under), (depth / 2, width / 2, height)), "top"))
    round_legs = rng.random() < 0.35
    xs = (-depth / 2 + li, depth / 2 - li - ls)
    ys = (-width / 2 + li, width / 2 - li - ls)
    for lx in xs:
        for ly in ys:
            if round_legs:
                c = (lx + ls / 2, ly + ls / 2)
                body.pieces.append(Piece(_cylinder((*c, 0.0), (*c, z_under), ls / 2, 16), "leg"))
            else:
                body.pieces.append(Piece(_box((lx, ly, 0.0), (lx + ls, ly + ls, z_under)), "leg"))
    # Aprons between the legs (back and sides); the front carries the drawer case.
    ta = 0.018
    hz = _u(rng, 0.12, 0.17)  # height of the drawer zone under the top
    ha = _u(rng, 0.06, hz)
    za = z_under - ha
    inner_y0, inner_y1 = -width / 2 + li + ls, width / 2 - li - ls
    inner_x0, inner_x1 = -depth / 2 + li + ls, depth / 2 - li - ls
    xo = depth / 2 - li - 0.005
    body.pieces.append(Piece(_box((xo - ta, inner_y0, za), (xo, inner_y1, z_under)), "board"))
    for sgn in (-1, 1):
        yo = sgn * (width / 2 - li - 0.005)
        ya, yb = sorted((yo, yo - sgn * ta))
        body.pieces.append(Piece(_box((inner_x0, ya, za), (inner_x1, yb, z_under)), "board"))
    x_front = -depth / 2 + li
    x_back = xo - ta
    pedestal = width > 0.9 and rng.random() < 0.45
    case_y0, case_y1 = inner_y0, inner_y1
    if not pedestal and rng.random() < 0.5:
        cw = (inner_y1 - inner_y0) * _u(rng, 0.5, 0.85)
        case_y0, case_y1 = -cw / 2, cw / 2
        for a, b in ((inner_y0, case_y0), (case_y1, inner_y1)):
            body.pieces.append(Piece(_box((x_front, a, za), (x_front + ta, b, z_under)), "board"))
    cw = case_y1 - case_y0
    n = int(np.clip(rng.integers(1, 4), 1, max(1, int(cw // 0.3))))
    drawers: _Split | _Leaf = _Leaf("drawer")
    if n > 1:
        drawers = _Split("y", _equalish(rng, n, 0.05), [_Leaf("drawer") for _ in range(n)])
    builder = _CaseBuilder(rng, style, body, parts)
    builder.build(x_front, x_back, case_y0, case_y1, z_under - hz, z_under, drawers, top=False)
    layout_name = f"table_{n}drawer"
    if pedestal:
        side = _pick(rng, ("left", "right"))
        pw = min(_u(rng, 0.3, 0.45), 0.5 * (inner_y1 - inner_y0))
        py0, py1 = (inner_y1 - pw, inner_y1) if side == "left" else (inner_y0, inner_y0 + pw)
        zb = _u(rng, 0.0, 0.05)
        p_ih = (z_under - hz - zb) - 2 * style.board
        door = _Leaf("door", hinge=side if rng.random() < 0.7 else ("right" if side == "left" else "left"))
        lay: _Split | _Leaf = door
        if p_ih > 0.4 and rng.random() < 0.35:
            lay = _Split("z", [p_ih - 0.14, 0.14], [door, _Leaf("drawer")])
        builder.build(x_front, x_back, py0, py1, zb, z_under - hz, lay)
        layout_name += f"_pedestal_{side}"
    dims = {"width": width, "depth": depth, "height": height, "top": tt, "leg": ls}
    return parts, layout_name, dims


_MAKERS = {"cabinet": _make_cabinet, "table": _make_table}
