"""Import of MBDyn input decks, for the subset of MBDyn that jfvbeam implements.

``load(path_or_text)`` parses an MBDyn input file and returns an :class:`MBDynModel`:
the built ``(model, params)``, the maps from MBDyn labels to jfvbeam ids, the integrator
settings of the problem block, and :meth:`MBDynModel.run` which runs the analysis the
deck asks for (time integration, a static solution for ``model: static``, or the modes
for ``eigenanalysis``).

Supported (everything else raises :class:`MBDynImportError`, a :class:`~jfvbeam.ModelError`
whose message starts with ``line N:`` of the offending statement or argument):

* lexical: ``#`` and ``/* */`` comments, statements ``description: arg, arg, ...;``,
  keywords compared case- and space-insensitively (as MBDyn does);
* ``set: [const] real|integer NAME = expr;`` (also ``ifndef``), and arithmetic
  expressions wherever a number goes: ``+ - * / ^``, parentheses, ``pi``, ``e``,
  ``sqrt sin cos tan asin acos atan atan2 exp log abs sinh cosh tanh``.  As in MBDyn's
  math parser, integer literals stay integers (``1/2`` is 0; write ``1./2``).
  Evaluated by a small recursive-descent parser (no ``eval``);
* ``begin: data`` (``problem: initial value``, or the older ``integrator: multistep``);
* ``begin: initial value`` / ``begin: multistep``: ``initial time``, ``final time``,
  ``time step``, ``method`` (``ms`` [rho_inf, default 0.6], ``crank nicolson``,
  ``implicit euler``), ``tolerance`` (residual [, solution]), ``max iterations``,
  ``eigenanalysis`` at the initial time (``lower`` / ``upper frequency limit`` filter the
  result); solver/output settings (linear solver, threads, derivatives ...) are accepted
  and ignored;
* ``begin: control data``: element counts are checked; ``model: static``; output and
  initial-assembly settings are ignored (jfvbeam starts from the given configuration);
* ``reference: label, position, ..., orientation, ..., velocity, ..., angular velocity, ...``
  and MBDyn's ``reference, {global | node | local | other node | other position |
  other orientation | <label>}, ...`` prefixes for positions, vectors, orientations and
  matrices; orientation matrices ``eye``, ``matr`` (9 values, row-wise), ``euler`` /
  ``euler123`` / ``euler313`` / ``euler321`` (radians), ``vector`` (rotation vector) and
  the two-vector form ``i1, v1, i2, v2`` (``guess`` for v2);
* ``begin: nodes``: ``structural: label, static|dynamic, position, orientation,
  velocity, angular velocity`` (node ids are the MBDyn labels);
* ``begin: elements``:
  ``beam3`` (offsets, section orientation of each evaluation point, constitutive laws
  ``linear elastic generic`` and ``linear viscoelastic generic`` with ``null | eye |
  diag | sym | anba | matr | 36 values`` 6x6 matrices and ``proportional, c`` damping,
  ``same``, ``reference, <constitutive law label>``);
  ``body`` (one mass: mass, centre of mass offset, inertia about the centre of mass,
  ``inertial, node | <orientation>``);
  joints ``clamp``, ``revolute hinge``, ``revolute rotation``, ``spherical hinge``,
  ``total joint`` (position / orientation locks; a rotation drive about one joint axis);
  a joint to a clamped node becomes a joint to the ground;
  ``force`` / ``couple`` (``absolute`` / ``follower``; ``single`` or ``component``
  vector drives; a follower force's arm becomes a follower couple);
  ``gravity`` (``uniform``, constant amplitude);
* drives (``drive caller: label, ...`` definitions too): a number, ``const``, ``null``,
  ``zero``, ``one``, ``unit``, ``time``, ``linear``, ``ramp`` (``forever`` too),
  ``step``, ``cosine`` / ``sine`` (``half`` or ``forever``), ``piecewise linear``,
  ``reference, <label>``; over the analysed interval they are exactly
  :mod:`jfvbeam.timefunctions` functions (jfvbeam's time is MBDyn's minus the initial time).

Inertia comes from ``body`` elements only (MBDyn's beam3 carries none), so the sections
have no mass; ``static`` and ``dynamic`` nodes are treated alike (a node carries inertia
only through bodies).  In a static problem each load takes its drive's value at the final
time and :meth:`MBDynModel.run` ramps it in as many load steps as the deck has time steps.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field

import numpy as np

from .errors import ModelError

__all__ = ["load", "MBDynModel", "MBDynImportError", "evaluate_expression"]


class MBDynImportError(ModelError):
    """A statement of an MBDyn deck that jfvbeam cannot import; the message names the line."""


# ----------------------------------------------------------------------------------------
# lexical level
# ----------------------------------------------------------------------------------------
@dataclass
class _Arg:
    text: str
    line: int


@dataclass
class _Statement:
    desc: str  # normalised description (before the colon)
    raw: str  # description as written
    args: list
    line: int


def _norm(s):
    """MBDyn keywords ignore case and blanks."""
    return re.sub(r"\s+", "", s).lower()


def _err(line, msg):
    return MBDynImportError(f"line {line}: {msg}")


def _statements(text):
    """Split a deck into statements (comments removed), keeping line numbers."""
    out = []
    i, n, line = 0, len(text), 1
    buf, buf_lines = [], []  # characters of the current statement and their lines
    while i < n:
        c = text[i]
        if c == "#":
            while i < n and text[i] != "\n":
                i += 1
            continue
        if c == "/" and i + 1 < n and text[i + 1] == "*":
            start = line
            j = text.find("*/", i + 2)
            if j < 0:
                raise _err(start, "unterminated /* comment")
            line += text.count("\n", i, j)
            buf.append(" ")
            buf_lines.append(line)
            i = j + 2
            continue
        if c == '"':
            start = line
            j = text.find('"', i + 1)
            if j < 0:
                raise _err(start, "unterminated string")
            for ch in text[i:j + 1]:
                buf.append(ch)
                buf_lines.append(line)
                if ch == "\n":
                    line += 1
            i = j + 1
            continue
        if c == ";":
            out.append((buf, buf_lines))
            buf, buf_lines = [], []
            i += 1
            continue
        buf.append(c)
        buf_lines.append(line)
        if c == "\n":
            line += 1
        i += 1
    if "".join(buf).strip():
        k = next(k for k, ch in enumerate(buf) if not ch.isspace())
        raise _err(buf_lines[k], "statement not terminated by ';'")
    stmts = []
    for chars, lines in out:
        s = "".join(chars)
        if not s.strip():
            continue
        first = next(k for k, ch in enumerate(chars) if not ch.isspace())
        colon = _find_top(s, ":")
        if colon is None:
            desc_raw, rest, rest_off = s, "", len(s)
        else:
            desc_raw, rest, rest_off = s[:colon], s[colon + 1:], colon + 1
        args = []
        if rest.strip():
            pos = rest_off
            for piece in _split_top(rest, ","):
                stripped = piece.strip()
                lead = len(piece) - len(piece.lstrip())
                ln = lines[min(pos + lead, len(lines) - 1)]
                if not stripped:
                    raise _err(ln, f"empty argument in statement '{desc_raw.strip()}'")
                args.append(_Arg(stripped, ln))
                pos += len(piece) + 1
        stmts.append(_Statement(_norm(desc_raw), " ".join(desc_raw.split()), args, lines[first]))
    return stmts


def _find_top(s, ch):
    q = False
    for k, c in enumerate(s):
        if c == '"':
            q = not q
        elif c == ch and not q:
            return k
    return None


def _split_top(s, sep):
    parts, depth, q, cur = [], 0, False, []
    for c in s:
        if c == '"':
            q = not q
        elif not q and c == "(":
            depth += 1
        elif not q and c == ")":
            depth -= 1
        if c == sep and depth == 0 and not q:
            parts.append("".join(cur))
            cur = []
        else:
            cur.append(c)
    parts.append("".join(cur))
    return parts


# ----------------------------------------------------------------------------------------
# expressions (no eval: a recursive-descent parser over a token list)
# ----------------------------------------------------------------------------------------
_TOKEN = re.compile(r"\s*(?:(\d+\.\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)|(\d+)|"
                    r"([A-Za-z_][A-Za-z_0-9]*)|(\*\*|[-+*/^(),]))")
_FUNCS = {
    "sqrt": (1, math.sqrt), "sin": (1, math.sin), "cos": (1, math.cos), "tan": (1, math.tan),
    "asin": (1, math.asin), "acos": (1, math.acos), "atan": (1, math.atan), "atan2": (2, math.atan2),
    "exp": (1, math.exp), "log": (1, math.log), "abs": (1, abs), "sinh": (1, math.sinh),
    "cosh": (1, math.cosh), "tanh": (1, math.tanh),
}
_CONSTS = {"pi": math.pi, "e": math.e}


class _ExprError(ValueError):
    pass


def _tokens(s):
    toks, pos = [], 0
    s = s.rstrip()
    while pos < len(s):
        m = _TOKEN.match(s, pos)
        if not m or m.end() == pos:
            raise _ExprError(f"unexpected character {s[pos:].strip()[:1]!r}")
        if m.group(1) is not None:
            toks.append(("num", float(m.group(1))))
        elif m.group(2) is not None:
            toks.append(("num", int(m.group(2))))
        elif m.group(3) is not None:
            toks.append(("id", m.group(3)))
        else:
            toks.append(("op", "^" if m.group(4) == "**" else m.group(4)))
        pos = m.end()
    return toks


def evaluate_expression(text, variables=None):
    """Value of an MBDyn arithmetic expression (int or float); raises ValueError."""
    variables = variables or {}
    toks = _tokens(text)
    pos = [0]

    def peek():
        return toks[pos[0]] if pos[0] < len(toks) else (None, None)

    def take():
        t = peek()
        pos[0] += 1
        return t

    def binop(op, a, b):
        if op == "+":
            return a + b
        if op == "-":
            return a - b
        if op == "*":
            return a * b
        if op == "/":
            if b == 0:
                raise _ExprError("division by zero")
            if isinstance(a, int) and isinstance(b, int):  # C integer division, as MBDyn
                q = abs(a) // abs(b)
                return q if (a >= 0) == (b >= 0) else -q
            return a / b
        if op == "^":
            if isinstance(a, int) and isinstance(b, int) and b >= 0:
                return a ** b
            return float(a) ** float(b)
        raise _ExprError(op)

    def expr():
        v = term()
        while peek() in (("op", "+"), ("op", "-")):
            v = binop(take()[1], v, term())
        return v

    def term():
        v = unary()
        while peek() in (("op", "*"), ("op", "/")):
            v = binop(take()[1], v, unary())
        return v

    def unary():
        if peek() == ("op", "-"):
            take()
            return -unary()
        if peek() == ("op", "+"):
            take()
            return unary()
        return power()

    def power():
        v = atom()
        if peek() == ("op", "^"):
            take()
            v = binop("^", v, unary())  # right associative, binds tighter than unary minus on the left
        return v

    def atom():
        kind, val = take()
        if kind == "num":
            return val
        if kind == "op" and val == "(":
            v = expr()
            if take() != ("op", ")"):
                raise _ExprError("missing ')'")
            return v
        if kind == "id":
            if peek() == ("op", "("):
                if val.lower() not in _FUNCS:
                    raise _ExprError(f"unknown function {val!r}")
                nargs, fn = _FUNCS[val.lower()]
                take()
                args = [expr()]
                while peek() == ("op", ","):
                    take()
                    args.append(expr())
                if take() != ("op", ")"):
                    raise _ExprError("missing ')'")
                if len(args) != nargs:
                    raise _ExprError(f"{val}() takes {nargs} argument(s)")
                try:
                    return float(fn(*[float(a) for a in args]))
                except (ValueError, OverflowError) as e:
                    raise _ExprError(f"{val}{tuple(args)}: {e}") from None
            if val in variables:
                return variables[val][0]
            if val in _CONSTS:
                return _CONSTS[val]
            raise _ExprError(f"unknown variable {val!r}")
        raise _ExprError("incomplete expression" if kind is None else f"unexpected {val!r}")

    v = expr()
    if pos[0] != len(toks):
        raise _ExprError(f"unexpected {toks[pos[0]][1]!r}")
    return v


# ----------------------------------------------------------------------------------------
# frames
# ----------------------------------------------------------------------------------------
@dataclass
class _Frame:
    x: np.ndarray
    R: np.ndarray
    v: np.ndarray
    w: np.ndarray


_GLOBAL = _Frame(np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3))


def _rot(axis, a):
    c, s = math.cos(a), math.sin(a)
    if axis == 0:
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == 1:
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _rotvec(phi):
    phi = np.asarray(phi, float)
    t = np.linalg.norm(phi)
    K = np.array([[0, -phi[2], phi[1]], [phi[2], 0, -phi[0]], [-phi[1], phi[0], 0]])
    if t < 1e-8:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + math.sin(t) / t * K + (1 - math.cos(t)) / t**2 * K @ K


# ----------------------------------------------------------------------------------------
# argument cursor of one statement
# ----------------------------------------------------------------------------------------
class _Cursor:
    def __init__(self, deck, st: _Statement):
        self.deck, self.st, self.args, self.k = deck, st, st.args, 0

    @property
    def line(self):
        if self.k < len(self.args):
            return self.args[self.k].line
        return self.args[-1].line if self.args else self.st.line

    def err(self, msg, line=None):
        return _err(self.line if line is None else line, msg)

    def more(self):
        return self.k < len(self.args)

    def peek_text(self):
        return self.args[self.k].text if self.more() else None

    def is_kw(self, *names):
        """Consume the next argument if it is one of the keywords ``names``."""
        if self.more() and _norm(self.args[self.k].text) in {_norm(n) for n in names}:
            self.k += 1
            return True
        return False

    def peek_kw(self, *names):
        return self.more() and _norm(self.args[self.k].text) in {_norm(n) for n in names}

    def word(self, what):
        if not self.more():
            raise self.err(f"'{self.st.raw}': missing {what}")
        a = self.args[self.k]
        self.k += 1
        return _norm(a.text), a

    def number(self, what="a number"):
        if not self.more():
            raise self.err(f"'{self.st.raw}': missing {what}")
        a = self.args[self.k]
        try:
            v = evaluate_expression(a.text, self.deck.vars)
        except _ExprError as e:
            raise _err(a.line, f"'{self.st.raw}': expected {what}, got '{a.text}' ({e})") from None
        self.k += 1
        return v

    def is_number(self):
        if not self.more():
            return False
        try:
            evaluate_expression(self.args[self.k].text, self.deck.vars)
            return True
        except _ExprError:
            return False

    def real(self, what="a number"):
        v = float(self.number(what))
        if not math.isfinite(v):
            raise self.err(f"'{self.st.raw}': {what} is not finite")
        return v

    def integer(self, what="an integer"):
        line = self.line
        v = self.number(what)
        if isinstance(v, float):
            if v != int(v):
                raise _err(line, f"'{self.st.raw}': {what} must be an integer, got {v}")
            v = int(v)
        return v

    def finish(self):
        if self.more():
            raise self.err(f"'{self.st.raw}': unexpected argument '{self.args[self.k].text}' "
                           f"(not supported by jfvbeam)")

    # -- vectors and matrices ----------------------------------------------------------
    def vec3(self, what="a vector"):
        if self.is_kw("null"):
            v = np.zeros(3)
        elif self.peek_kw("default"):
            raise self.err(f"'{self.st.raw}': 'default' values are not supported by jfvbeam")
        else:
            v = np.array([self.real(what) for _ in range(3)])
        if self.is_kw("scale"):
            v = v * self.real("a scale factor")
        return v

    def ref(self):
        """MBDyn's ``reference, ...`` prefix: (kind, frame or None)."""
        if not self.is_kw("reference"):
            return "unknown", None
        for kw in ("global", "node", "local", "other position", "other orientation", "other node"):
            if self.is_kw(kw):
                return kw.replace(" ", ""), None
        line = self.line
        label = self.integer("a reference frame label")
        if label not in self.deck.refs:
            raise _err(line, f"'{self.st.raw}': reference {label} is undefined")
        return "reference", self.deck.refs[label]

    def pos_abs(self, rf=_GLOBAL):
        kind, ref = self.ref()
        if kind in ("global", "unknown"):
            return self.vec3("a position")
        if kind == "node":
            return rf.x + rf.R @ self.vec3("a position")
        if kind == "local":
            R = self.mat_r2vec()
            return rf.x + rf.R @ (R @ self.vec3("a position"))
        if kind == "reference":
            return ref.x + ref.R @ self.vec3("a position")
        raise self.err(f"'{self.st.raw}': 'reference, {kind}' is meaningless here")

    def pos_rel(self, rf, other=None):
        """Offset in the frame ``rf``; ``other`` = (frame, offset) of the other node of a joint."""
        kind, ref = self.ref()
        if kind == "global":
            return rf.R.T @ (self.vec3("a position") - rf.x)
        if kind in ("node", "unknown"):
            return self.vec3("an offset")
        if kind == "local":
            R = self.mat_r2vec()
            return R @ self.vec3("an offset")
        if kind == "reference":
            return rf.R.T @ (ref.x + ref.R @ self.vec3("a position") - rf.x)
        if kind == "otherposition" and other is not None:
            of, ox = other
            return rf.R.T @ (of.x + of.R @ (ox + self.vec3("an offset")) - rf.x)
        if kind == "othernode" and other is not None:
            of, _ = other
            return rf.R.T @ (of.x + of.R @ self.vec3("an offset") - rf.x)
        raise self.err(f"'{self.st.raw}': 'reference, {kind}' is meaningless here")

    def vec_abs(self, rf=_GLOBAL):
        kind, ref = self.ref()
        if kind in ("global", "unknown"):
            return self.vec3()
        if kind == "node":
            return rf.R @ self.vec3()
        if kind == "local":
            R = self.mat_r2vec()
            return rf.R @ (R @ self.vec3())
        if kind == "reference":
            return ref.R @ self.vec3()
        raise self.err(f"'{self.st.raw}': 'reference, {kind}' is meaningless here")

    def vec_rel(self, rf):
        kind, ref = self.ref()
        if kind == "global":
            return rf.R.T @ self.vec3()
        if kind in ("node", "unknown"):
            return self.vec3()
        if kind == "local":
            R = self.mat_r2vec()
            return R @ self.vec3()
        if kind == "reference":
            return rf.R.T @ (ref.R @ self.vec3())
        raise self.err(f"'{self.st.raw}': 'reference, {kind}' is meaningless here")

    def vel_abs(self, rf, x):
        kind, ref = self.ref()
        if kind in ("global", "unknown"):
            return self.vec3("a velocity")
        if kind == "node":
            return rf.v + rf.R @ self.vec3("a velocity") + np.cross(rf.w, x - rf.x)
        if kind == "local":
            R = self.mat_r2vec()
            return rf.v + rf.R @ (R @ self.vec3("a velocity")) + np.cross(rf.w, x - rf.x)
        if kind == "reference":
            return ref.v + ref.R @ self.vec3("a velocity") + np.cross(ref.w, x - ref.x)
        raise self.err(f"'{self.st.raw}': 'reference, {kind}' is meaningless here")

    def ome_abs(self, rf=_GLOBAL):
        kind, ref = self.ref()
        if kind in ("global", "unknown"):
            return self.vec3("an angular velocity")
        if kind == "node":
            return rf.w + rf.R @ self.vec3("an angular velocity")
        if kind == "local":
            R = self.mat_r2vec()
            return rf.w + rf.R @ (R @ self.vec3("an angular velocity"))
        if kind == "reference":
            return ref.w + ref.R @ self.vec3("an angular velocity")
        raise self.err(f"'{self.st.raw}': 'reference, {kind}' is meaningless here")

    def rot_abs(self, rf=_GLOBAL):
        kind, ref = self.ref()
        if kind in ("global", "unknown"):
            return self.mat_r2vec()
        if kind in ("node", "local"):
            return rf.R @ self.mat_r2vec()
        if kind == "reference":
            return ref.R @ self.mat_r2vec()
        raise self.err(f"'{self.st.raw}': 'reference, {kind}' is meaningless here")

    def rot_rel(self, rf, other=None):
        """Orientation relative to ``rf``; ``other`` = (frame, relative orientation) of the other node."""
        kind, ref = self.ref()
        if kind == "global":
            return rf.R.T @ self.mat_r2vec()
        if kind in ("node", "local", "unknown"):
            return self.mat_r2vec()
        if kind == "reference":
            return rf.R.T @ (ref.R @ self.mat_r2vec())
        if kind == "otherorientation" and other is not None:
            of, oR = other
            return rf.R.T @ (of.R @ oR @ self.mat_r2vec())
        if kind == "othernode" and other is not None:
            of, _ = other
            return rf.R.T @ (of.R @ self.mat_r2vec())
        raise self.err(f"'{self.st.raw}': 'reference, {kind}' is meaningless here")

    def mat_r2vec(self):
        line = self.line
        if self.is_kw("eye"):
            return np.eye(3)
        if self.is_kw("matr"):
            R = np.array([self.real("a matrix entry") for _ in range(9)]).reshape(3, 3)
            tol = 1e-12
            if self.is_kw("tolerance"):
                tol = self.real("a tolerance")
            if np.max(np.abs(R.T @ R - np.eye(3))) > max(tol, 1e-9) or np.linalg.det(R) < 0:
                raise _err(line, f"'{self.st.raw}': orientation matrix (matr) is not a proper orthonormal rotation")
            return R
        if self.is_kw("euler", "euler123"):
            a = [self.real("an angle") for _ in range(3)]
            return _rot(0, a[0]) @ _rot(1, a[1]) @ _rot(2, a[2])
        if self.is_kw("euler313"):
            a = [self.real("an angle") for _ in range(3)]
            return _rot(2, a[0]) @ _rot(0, a[1]) @ _rot(2, a[2])
        if self.is_kw("euler321"):
            a = [self.real("an angle") for _ in range(3)]
            return _rot(2, a[0]) @ _rot(1, a[1]) @ _rot(0, a[2])
        if self.is_kw("vector"):
            return _rotvec([self.real("a rotation vector component") for _ in range(3)])
        if self.peek_kw("euler parameters"):
            raise self.err(f"'{self.st.raw}': orientation 'euler parameters' is not supported by jfvbeam")
        if not self.is_number():
            raise self.err(f"'{self.st.raw}': expected an orientation matrix, got '{self.peek_text()}'")
        i1 = self.integer("an axis index (1, 2 or 3)")
        v1 = np.array([self.real("a vector component") for _ in range(3)])
        i2 = self.integer("an axis index (1, 2 or 3)")
        if self.is_kw("guess"):
            a = np.abs(v1)
            imax, imin = int(np.argmax(a)), int(np.argmin(a))
            if imax == imin:
                imin = (imax + 1) % 3
            v2 = np.zeros(3)
            v2[imin] = 1.0
            v2[imax] = -v1[imin] / v1[imax]
        else:
            v2 = np.array([self.real("a vector component") for _ in range(3)])
        return _two_vectors(i1, v1, i2, v2, line, self.st.raw)

    def mat3(self):
        """A general 3x3 matrix (``null``, ``eye``, ``diag``, ``sym``, ``skew``, 9 values)."""
        if self.is_kw("null"):
            return np.zeros((3, 3))
        if self.is_kw("eye"):
            m = np.eye(3)
        elif self.is_kw("diag"):
            m = np.diag([self.real() for _ in range(3)])
        elif self.is_kw("sym"):
            m = _sym([self.real() for _ in range(6)], 3)
        elif self.is_kw("skew"):
            v = [self.real() for _ in range(3)]
            m = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        else:
            self.is_kw("matr")
            m = np.array([self.real("a matrix entry") for _ in range(9)]).reshape(3, 3)
        if self.is_kw("scale"):
            m = m * self.real("a scale factor")
        return m

    def mat_rel(self, rf):
        kind, ref = self.ref()
        if kind == "global":
            return rf.R.T @ self.mat3() @ rf.R
        if kind in ("node", "local", "unknown"):
            return self.mat3()
        if kind == "reference":
            M = self.mat3()
            return rf.R.T @ ref.R @ M @ ref.R.T @ rf.R
        raise self.err(f"'{self.st.raw}': 'reference, {kind}' is meaningless here")

    def mat6(self):
        if self.is_kw("null"):
            return np.zeros((6, 6))
        if self.is_kw("eye"):
            m = np.eye(6)
        elif self.is_kw("diag"):
            m = np.diag([self.real("a matrix entry") for _ in range(6)])
        elif self.is_kw("sym"):
            m = _sym([self.real("a matrix entry") for _ in range(21)], 6)
        elif self.is_kw("anba"):
            # ANBA ordering: x = e2, y = e3, z = e1 (MBDyn's HighParser::GetMat6x6)
            perm = [1, 2, 0, 4, 5, 3]
            a = np.array([self.real("a matrix entry") for _ in range(36)]).reshape(6, 6)
            m = np.zeros((6, 6))
            for i in range(6):
                for j in range(6):
                    m[perm[i], perm[j]] = a[i, j]
        else:
            self.is_kw("matr")
            m = np.array([self.real("a matrix entry") for _ in range(36)]).reshape(6, 6)
        if self.is_kw("scale"):
            m = m * self.real("a scale factor")
        return m


def _sym(vals, n):
    m = np.zeros((n, n))
    k = 0
    for i in range(n):
        for j in range(i, n):
            m[i, j] = m[j, i] = vals[k]
            k += 1
    return m


def _two_vectors(i1, v1, i2, v2, line, what):
    """MBDyn's ``MatR2vec``: axis |i1| along v1, axis |i2| in the plane of v1 and v2."""
    if abs(i1) not in (1, 2, 3) or abs(i2) not in (1, 2, 3) or abs(i1) == abs(i2):
        raise _err(line, f"'{what}': two-vector orientation needs two different axis indices in 1..3, "
                         f"got {i1} and {i2}")
    n1 = np.linalg.norm(v1)
    if n1 == 0:
        raise _err(line, f"'{what}': first vector of the orientation is zero")
    a = v1 / n1 * np.sign(i1)
    b = v2 * np.sign(i2)
    b = b - a * (a @ b)
    nb = np.linalg.norm(b)
    if nb <= 1e-12 * max(np.linalg.norm(v2), 1e-300):
        raise _err(line, f"'{what}': the two vectors of the orientation are parallel")
    b = b / nb
    E = [None, None, None]
    E[abs(i1) - 1], E[abs(i2) - 1] = a, b
    k = 3 - (abs(i1) - 1) - (abs(i2) - 1)
    E[k] = np.cross(E[(k + 1) % 3], E[(k + 2) % 3])
    return np.stack(E, 1)


# ----------------------------------------------------------------------------------------
# drives
# ----------------------------------------------------------------------------------------
@dataclass
class _Drive:
    """A scalar drive: value(t) in MBDyn time and its jfvbeam time function."""

    value: object  # callable t -> float (MBDyn time)
    tf: object  # jfvbeam TimeFunction (jfvbeam time = MBDyn time - initial time) or None for const
    const: float | None  # value if constant
    text: str


@dataclass
class MBDynModel:
    """An imported MBDyn deck.

    ``model``, ``params``: the built jfvbeam model.  ``nodes``: MBDyn structural node label
    -> jfvbeam node id (the label itself); ``beams``, ``bodies``, ``joints``, ``loads``:
    element label -> jfvbeam id(s) (``loads`` maps a ``force`` / ``couple`` label to a
    tuple of load ids, one per component of a ``component`` drive, suffixed "x"/"y"/"z";
    ``joints`` maps a clamp label to its node).  ``problem``:
    "dynamic", "static" or "eigenanalysis"; ``initial_time``, ``final_time``, ``time_step``
    (s), ``method`` (jfvbeam integrator name), ``rho_inf``, ``max_iterations``,
    ``tolerance`` (MBDyn's residual and solution tolerances, informative: jfvbeam's own
    scaled Newton tests are used, which are tighter), ``eigen`` (eigenanalysis options),
    ``save_every`` (``output frequency``), ``variables`` (the ``set:`` values).
    """

    model: object
    params: object
    nodes: dict
    beams: dict
    bodies: dict
    joints: dict
    loads: dict
    problem: str
    initial_time: float
    final_time: float
    time_step: float
    method: str
    rho_inf: float
    max_iterations: int
    tolerance: tuple
    eigen: dict
    save_every: int
    variables: dict
    source: str
    static_model: bool = False
    n_steps: int = 1
    references: dict = field(default_factory=dict, repr=False)

    def newton_options(self, **kw):
        from .newton import NewtonOptions

        base = dict(xtol=1e-10, max_iter=int(self.max_iterations), jacobian_reuse=4)
        base.update(kw)
        return NewtonOptions(**base)

    def simulate(self, **kw):
        """``jfvbeam.simulate`` from the initial to the final time with the deck's step,
        method and rho_inf (keywords override, e.g. ``save_every``, ``newton_options``)."""
        from .analyses.dynamic import simulate

        args = dict(integrator=self.method, rho_inf=self.rho_inf, save_every=self.save_every,
                    newton_options=self.newton_options())
        args.update(kw)
        return simulate(self.model, self.params, self.final_time - self.initial_time, self.time_step, **args)

    def solve_static(self, **kw):
        """``jfvbeam.solve_static`` with the loads at the final time, in as many load steps
        as the deck has time steps (keywords override)."""
        from .analyses.static import solve_static
        from .newton import NewtonOptions

        args = dict(steps=self.n_steps, newton_options=NewtonOptions(max_iter=int(self.max_iterations)))
        args.update(kw)
        return solve_static(self.model, self.params, **args)

    def solve_modes(self, n_modes=None, **kw):
        """``jfvbeam.solve_modes`` at the reference configuration; returns the ModalResult
        restricted to the deck's lower / upper frequency limits (if any)."""
        from .analyses.modal import solve_modes

        r = solve_modes(self.model, self.params, n_modes=n_modes, **kw)
        lo, hi = self.eigen.get("lower", None), self.eigen.get("upper", None)
        if lo is None and hi is None:
            return r
        keep = np.ones(len(r.frequencies), bool)
        if lo is not None:
            keep &= r.frequencies >= lo
        if hi is not None:
            keep &= r.frequencies <= hi
        return type(r)(r.frequencies[keep], r.damping_ratios[keep], r.eigenvalues[keep], r.shapes[keep],
                       tuple(lb for lb, k in zip(r.labels, keep) if k), r.node_ids)

    def run(self, **kw):
        """The analysis the deck asks for: modes (``eigenanalysis``), a static solution
        (``model: static``) or the time history."""
        if self.problem == "eigenanalysis":
            return self.solve_modes(**kw)
        if self.problem == "static":
            return self.solve_static(**kw)
        return self.simulate(**kw)


# ----------------------------------------------------------------------------------------
# the deck reader
# ----------------------------------------------------------------------------------------
_IGNORED_PROBLEM = {
    "derivativestolerance", "derivativesmaxiterations", "derivativescoefficient", "linearsolver", "threads",
    "output", "abortafter", "nonlinearsolver", "modifyresidualtest", "realtime", "print", "outputmeter",
}
_IGNORED_CONTROL = {
    "defaultorientation", "defaultoutput", "outputfrequency", "outputprecision", "outputresults", "print",
    "title", "defaultbeamoutput", "outputmeter", "skipinitialjointassembly", "initialstiffness",
    "initialtolerance", "maxinitialiterations", "usesmatrix", "defaultscale", "readsolutionarray",
    "selectiveinverse", "tolerance", "maxiterations",
}
_COUNTS = {"structuralnodes": "nodes", "rigidbodies": "bodies", "joints": "joints", "beams": "beams",
           "forces": "forces"}
_UNSUPPORTED_COUNTS = {
    "electricnodes", "abstractnodes", "hydraulicnodes", "parameternodes", "thermalnodes", "electricbulknodes",
    "aerodynamicelements", "aircraftinstruments", "airproperties", "automaticstructuralelements", "bulkelements",
    "electricelements", "externalelements", "genels", "hydraulicelements", "inducedvelocityelements",
    "loadableelements", "plates", "rotors", "outputelements", "thermalelements", "drivecallers", "inertia",
    "joint regularizations", "jointregularizations", "solids", "surfaceloads", "membranes", "shells",
}


class _Deck:
    def __init__(self, text, source):
        from .model import ModelBuilder

        self.source = source
        self.vars = {}  # name -> (value, const)
        self.refs = {0: _GLOBAL}
        self.drives = {}
        self.laws = {}
        self.b = ModelBuilder()
        self.frames = {}  # node label -> _Frame
        self.node_line = {}
        self.beams, self.bodies, self.joints, self.loads = {}, {}, {}, {}
        self.clamped = set()
        self.pending_joints = []  # joints resolved after the elements block (clamped nodes known)
        self.counts = {"nodes": 0, "bodies": 0, "joints": 0, "beams": 0, "forces": 0}
        self.declared = {}
        self.gravity = None
        self.problem_name = None
        self.static_model = False
        self.t0, self.tf, self.dt, self.dt_line = 0.0, None, None, 1
        self.method, self.rho = "ms", 0.6
        self.max_it, self.tol = 20, (1e-6, 0.0)
        self.eigen = None
        self.save_every = 1
        self.statements = _statements(text)

    # -- top level -----------------------------------------------------------------------
    def read(self):
        block = None
        seen = set()
        for st in self.statements:
            if st.desc == "set":
                self.do_set(st)
                continue
            if st.desc in ("remark", "print"):
                continue
            if st.desc == "include":
                raise _err(st.line, "'include' is not supported by jfvbeam (paste the included file in the deck)")
            if st.desc == "begin":
                if block is not None:
                    raise _err(st.line, f"'begin' inside block '{block}'")
                c = _Cursor(self, st)
                name, _ = c.word("a block name")
                c.finish()
                block = name
                if name in seen:
                    raise _err(st.line, f"block '{name}' appears twice")
                seen.add(name)
                if name not in ("data", "initialvalue", "multistep", "controldata", "nodes", "elements"):
                    raise _err(st.line, f"block 'begin: {st.args[0].text}' is not supported by jfvbeam")
                if name in ("initialvalue", "multistep"):
                    if self.problem_name is None:
                        raise _err(st.line, f"'begin: {st.args[0].text}' before the data block's problem")
                    if _norm(self.problem_name) != name:
                        raise _err(st.line, f"block '{st.args[0].text}' does not match the problem "
                                            f"'{self.problem_name}' of the data block")
                continue
            if st.desc == "end":
                c = _Cursor(self, st)
                name, _ = c.word("a block name")
                c.finish()
                if name != block:
                    raise _err(st.line, f"'end: {st.args[0].text}' does not close block '{block}'")
                if block == "controldata":
                    pass
                block = None
                continue
            if st.desc == "reference":  # allowed anywhere, like set
                self.do_reference(st)
                continue
            if st.desc == "drivecaller":
                self.do_drive_caller(st)
                continue
            if st.desc == "constitutivelaw":
                self.do_constitutive_law(st)
                continue
            if block is None:
                raise _err(st.line, f"statement '{st.raw}' outside any block is not supported by jfvbeam")
            getattr(self, "blk_" + block)(st)
        if block is not None:
            raise _err(self.statements[-1].line if self.statements else 1, f"block '{block}' is not closed")
        if "data" not in seen:
            raise _err(1, "the deck has no 'begin: data' block")
        if self.problem_name is None:
            raise _err(1, "the data block names no problem")
        for need in ("initialvalue" if _norm(self.problem_name) == "initialvalue" else "multistep", "nodes"):
            if need not in seen:
                raise _err(self.statements[-1].line, f"the deck has no '{need}' block")
        return self.finalize()

    # -- set / references / named items --------------------------------------------------
    def do_set(self, st):
        if len(st.args) != 1:
            raise _err(st.line, "'set' takes one declaration 'set: [const] real NAME = expression;'")
        a = st.args[0]
        m = re.fullmatch(r"\s*(ifndef\s+)?(const\s+)?(real|integer|bool)?\s*([A-Za-z_][A-Za-z_0-9]*)\s*=(.*)",
                         a.text, re.S)
        if not m:
            raise _err(a.line, f"'set: {a.text}': expected '[const] real|integer NAME = expression' "
                               f"(string variables are not supported by jfvbeam)")
        ifndef, const, typ, name, expr = m.groups()
        if name in _FUNCS or name in ("pi", "e") and typ is None:
            raise _err(a.line, f"'set: {a.text}': '{name}' is a built-in name")
        if name in self.vars:
            if ifndef:
                return
            if typ is not None:
                raise _err(a.line, f"'set: {a.text}': variable '{name}' is already declared")
            if self.vars[name][1]:
                raise _err(a.line, f"'set: {a.text}': '{name}' is a const variable")
            typ = "integer" if isinstance(self.vars[name][0], int) else "real"
        elif typ is None:
            raise _err(a.line, f"'set: {a.text}': undeclared variable '{name}' (write 'real {name} = ...')")
        try:
            v = evaluate_expression(expr, self.vars)
        except _ExprError as e:
            raise _err(a.line, f"'set: {a.text}': {e}") from None
        if typ == "integer":
            v = int(v)  # C truncation, as MBDyn
        elif typ == "bool":
            v = int(bool(v))
        else:
            v = float(v)
        self.vars[name] = (v, bool(const))

    def do_reference(self, st):
        c = _Cursor(self, st)
        line = c.line
        label = c.integer("a reference label")
        if label in self.refs:
            raise _err(line, f"reference {label} already defined")
        c.is_kw("position")
        x = c.pos_abs()
        c.is_kw("orientation")
        R = c.rot_abs()
        v = w = np.zeros(3)
        if c.more():
            c.is_kw("velocity")
            v = c.vel_abs(_GLOBAL, x)
            if c.more():
                c.is_kw("angular velocity")
                w = c.ome_abs()
        c.finish()
        self.refs[label] = _Frame(x, R, v, w)

    def do_drive_caller(self, st):
        c = _Cursor(self, st)
        line = c.line
        label = c.integer("a drive caller label")
        if label in self.drives:
            raise _err(line, f"drive caller {label} already defined")
        self.drives[label] = self.drive(c)
        c.finish()

    def do_constitutive_law(self, st):
        c = _Cursor(self, st)
        line = c.line
        label = c.integer("a constitutive law label")
        dim = c.integer("the constitutive law dimension")
        if dim != 6:
            raise _err(line, f"constitutive law {label}: only 6D laws (for beams) are supported by jfvbeam")
        if label in self.laws:
            raise _err(line, f"constitutive law {label} already defined")
        self.laws[label] = self.law(c)
        c.finish()

    # -- data / problem / control ----------------------------------------------------------
    def blk_data(self, st):
        c = _Cursor(self, st)
        if st.desc == "problem":
            name, a = c.word("a problem")
            if name != "initialvalue":
                raise _err(a.line, f"problem '{a.text}' is not supported by jfvbeam (only 'initial value')")
            self.problem_name = "initial value"
        elif st.desc == "integrator":
            name, a = c.word("an integrator")
            if name != "multistep":
                raise _err(a.line, f"integrator '{a.text}' is not supported by jfvbeam (only 'multistep')")
            self.problem_name = "multistep"
        else:
            raise _err(st.line, f"data statement '{st.raw}' is not supported by jfvbeam")
        c.finish()

    def blk_initialvalue(self, st):
        c = _Cursor(self, st)
        d = st.desc
        if d == "initialtime":
            self.t0 = c.real("the initial time")
        elif d == "finaltime":
            if c.is_kw("forever"):
                raise _err(st.line, "'final time: forever' is not supported by jfvbeam")
            self.tf = c.real("the final time")
        elif d == "timestep":
            self.dt_line = st.line
            self.dt = c.real("the time step")
            if not self.dt > 0:
                raise _err(st.line, f"time step must be > 0, got {self.dt}")
        elif d == "method":
            name, a = c.word("a method")
            if name == "ms":
                self.method = "ms"
                if c.more():
                    self.rho = self.const_drive(c, "rho_inf")
                    if c.more():  # algebraic rho_inf: jfvbeam uses one value
                        rho_a = self.const_drive(c, "algebraic rho_inf")
                        if abs(rho_a - self.rho) > 0:
                            raise _err(a.line, "method 'ms' with a different algebraic rho_inf is not supported by "
                                               "jfvbeam (one rho_inf for all equations)")
                else:
                    self.rho = 0.6
                if not 0.0 <= self.rho <= 1.0:
                    raise _err(a.line, f"method 'ms': rho_inf must be in [0, 1], got {self.rho}")
            elif name == "cranknicolson":
                self.method, self.rho = "trapezoidal", 1.0
            elif name == "impliciteuler":
                self.method, self.rho = "euler", 0.0
            else:
                raise _err(a.line, f"integration method '{a.text}' is not supported by jfvbeam "
                                   f"(supported: ms, crank nicolson, implicit euler)")
        elif d == "tolerance":
            res = 0.0 if c.is_kw("null") else c.real("the residual tolerance")
            if c.is_kw("test"):
                c.word("a test")
            sol = 0.0
            if c.more():
                sol = 0.0 if c.is_kw("null") else c.real("the solution tolerance")
                if c.is_kw("test"):
                    c.word("a test")
            self.tol = (res, sol)
        elif d == "maxiterations":
            self.max_it = c.integer("the maximum number of iterations")
            if c.is_kw("at most"):
                pass
            if self.max_it < 1:
                raise _err(st.line, "max iterations must be >= 1")
        elif d == "eigenanalysis":
            self.read_eigen(c, st)
            return
        elif d in _IGNORED_PROBLEM:
            return
        else:
            raise _err(st.line, f"problem statement '{st.raw}' is not supported by jfvbeam")
        c.finish()

    blk_multistep = blk_initialvalue

    def read_eigen(self, c, st):
        line = c.line
        if c.is_kw("list"):
            n = c.integer("the number of eigenanalysis times")
            times = [c.real("a time") for _ in range(n)]
        else:
            times = [c.real("the eigenanalysis time")]
        if len(times) != 1 or abs(times[0] - self.t0) > 1e-12 * max(1.0, abs(self.t0)):
            raise _err(line, "eigenanalysis: only one analysis at the initial time (the reference configuration) "
                             "is supported by jfvbeam")
        eig = {}
        while c.more():
            if c.is_kw("lower frequency limit"):
                eig["lower"] = c.real("a frequency")
            elif c.is_kw("upper frequency limit"):
                eig["upper"] = c.real("a frequency")
            elif c.is_kw("use lapack"):
                pass
            elif c.is_kw("use arpack", "use jdqz"):  # their numeric settings
                while c.is_number():
                    c.real()
            elif c.is_kw("output eigenvectors", "output geometry", "output matrices", "output full matrices",
                         "output sparse matrices", "balance"):
                if c.is_kw("no", "permute", "scale", "all"):
                    pass
            elif c.is_kw("parameter"):
                c.real("the eigenanalysis parameter")
            else:
                raise c.err(f"eigenanalysis option '{c.peek_text()}' is not supported by jfvbeam")
        self.eigen = eig

    def blk_controldata(self, st):
        c = _Cursor(self, st)
        d = st.desc
        if d in _COUNTS:
            self.declared[_COUNTS[d]] = (c.integer("a count"), st.line)
        elif d == "gravity":
            self.declared["gravity"] = (1, st.line)
            return
        elif d == "model":
            name, a = c.word("a model kind")
            if name != "static":
                raise _err(a.line, f"model '{a.text}' is not supported by jfvbeam (only 'static')")
            self.static_model = True
        elif d in _UNSUPPORTED_COUNTS:
            n = c.integer("a count") if c.more() else 1
            if n:
                raise _err(st.line, f"'{st.raw}' items are not supported by jfvbeam")
        elif d in _IGNORED_CONTROL:
            if d == "outputfrequency":
                self.save_every = c.integer("an output frequency")
            return
        else:
            raise _err(st.line, f"control data statement '{st.raw}' is not supported by jfvbeam")
        c.finish()

    # -- nodes -------------------------------------------------------------------------
    def blk_nodes(self, st):
        c = _Cursor(self, st)
        if st.desc == "output":
            return
        if st.desc != "structural":
            raise _err(st.line, f"node type '{st.raw}' is not supported by jfvbeam (only 'structural')")
        line = c.line
        label = c.integer("a node label")
        if label in self.frames:
            raise _err(line, f"structural node {label} already defined (line {self.node_line[label]})")
        kind, a = c.word("a node type")
        if kind not in ("static", "dynamic"):
            raise _err(a.line, f"structural node {label}: node type '{a.text}' is not supported by jfvbeam "
                               f"(only static and dynamic)")
        x = c.pos_abs()
        R = c.rot_abs()
        v = c.vel_abs(_GLOBAL, x)
        w = c.ome_abs()
        while c.more():
            if c.is_kw("output"):
                c.word("yes / no")
            elif c.is_kw("assembly"):
                for _ in range(3):
                    c.real("an assembly setting")
            elif c.is_kw("scale"):
                c.real("a scale")
            else:
                c.finish()
        with self.at(line):
            self.b.add_node(label, x, R, v, w)
        self.frames[label] = _Frame(x, R, v, w)
        self.node_line[label] = line
        self.counts["nodes"] += 1

    def node(self, c, what):
        line = c.line
        label = c.integer(f"the node label of {what}")
        if label not in self.frames:
            raise _err(line, f"{what}: structural node {label} is not defined")
        return label, self.frames[label]

    class _At:
        def __init__(self, line):
            self.line = line

        def __enter__(self):
            return self

        def __exit__(self, et, ev, tb):
            if et is not None and issubclass(et, ModelError) and not isinstance(ev, MBDynImportError):
                raise _err(self.line, str(ev)) from None
            return False

    def at(self, line):
        return self._At(line)

    # -- elements ----------------------------------------------------------------------
    def blk_elements(self, st):
        d = st.desc
        if d == "output":
            return
        if d == "beam3":
            return self.el_beam3(st)
        if d == "body":
            return self.el_body(st)
        if d == "joint":
            return self.el_joint(st)
        if d in ("force", "couple"):
            return self.el_force(st)
        if d == "gravity":
            return self.el_gravity(st)
        raise _err(st.line, f"element type '{st.raw}' is not supported by jfvbeam")

    def law(self, c):
        """A 6D constitutive law -> (D, E or None) with E possibly a scalar (proportional)."""
        if c.is_kw("reference"):
            line = c.line
            label = c.integer("a constitutive law label")
            if label not in self.laws:
                raise _err(line, f"constitutive law {label} is undefined")
            return self.laws[label]
        name, a = c.word("a constitutive law")
        if name == "linearelasticgeneric":
            D = c.mat6()
            E = None
        elif name == "linearviscoelasticgeneric":
            D = c.mat6()
            if c.is_kw("proportional"):
                E = c.real("the proportional damping coefficient")
            else:
                E = c.mat6()
        else:
            raise _err(a.line, f"constitutive law '{a.text}' is not supported by jfvbeam (supported: linear elastic "
                               f"generic, linear viscoelastic generic)")
        if c.peek_kw("prestress", "prestrain"):
            raise c.err(f"constitutive law '{a.text}': '{c.peek_text()}' is not supported by jfvbeam")
        return (D, E)

    def el_beam3(self, st):
        from .sections import Section

        c = _Cursor(self, st)
        line = c.line
        label = c.integer("a beam label")
        if label in self.beams:
            raise _err(line, f"beam {label} already defined")
        nodes, offs = [], []
        for k in range(3):
            n, fr = self.node(c, f"beam3 {label}")
            c.is_kw("position")
            offs.append(c.pos_rel(fr))
            nodes.append(n)
        orient, laws = [], []
        for k in range(2):
            if k == 1 and c.is_kw("same"):
                orient.append(orient[0])
            else:
                c.is_kw("orientation")
                if c.peek_kw("from nodes"):
                    raise c.err(f"beam3 {label}: section orientation 'from nodes' is not supported by jfvbeam")
                orient.append(c.rot_abs())
            if k == 1 and c.is_kw("same"):
                laws.append(laws[0])
            else:
                laws.append(self.law(c))
        while c.more():
            if c.is_kw("output"):
                c.word("yes / no")
            else:
                c.finish()
        secs = [Section(np.asarray(D, float), None if E is None else (E if np.ndim(E) else float(E)))
                for D, E in laws]
        bid = ("beam", label)
        with self.at(line):
            self.b.add_beam(bid, nodes, secs[0], secs[1], offsets=np.array(offs), orientation=np.stack(orient))
        self.beams[label] = bid
        self.counts["beams"] += 1

    def el_body(self, st):
        c = _Cursor(self, st)
        line = c.line
        label = c.integer("a body label")
        if label in self.bodies:
            raise _err(line, f"body {label} already defined")
        n, fr = self.node(c, f"body {label}")
        if c.peek_kw("condense", "variable mass"):
            raise c.err(f"body {label}: '{c.peek_text()}' bodies are not supported by jfvbeam (one mass per body)")
        m = c.real("the mass")
        cm = c.pos_rel(fr)
        J = c.mat_rel(fr)
        if c.is_kw("inertial"):
            if not c.is_kw("node"):
                Rh = c.rot_rel(fr)
                J = Rh @ J @ Rh.T
        while c.more():
            if c.is_kw("output"):
                c.word("yes / no")
            else:
                c.finish()
        with self.at(line):
            self.b.add_body(n, m, cm, J)
        self.bodies[label] = n
        self.counts["bodies"] += 1

    # joints: parse now, add after all elements (a joint to a clamped node becomes grounded)
    def el_joint(self, st):
        c = _Cursor(self, st)
        line = c.line
        label = c.integer("a joint label")
        if label in self.joints or any(j["label"] == label for j in self.pending_joints):
            raise _err(line, f"joint {label} already defined")
        kind, a = c.word("a joint type")
        if kind == "clamp":
            n, fr = self.node(c, f"clamp {label}")
            c.is_kw("position")
            if not c.is_kw("node"):
                x = c.pos_abs(fr)
                if np.linalg.norm(x - fr.x) > 1e-12 * max(1.0, np.linalg.norm(fr.x)):
                    raise _err(line, f"clamp {label}: a clamp away from the node's position is not supported by "
                                     f"jfvbeam (use 'node')")
            c.is_kw("orientation")
            if not c.is_kw("node"):
                R = c.rot_abs(fr)
                if np.max(np.abs(R - fr.R)) > 1e-12:
                    raise _err(line, f"clamp {label}: a clamp orientation other than the node's is not supported "
                                     f"by jfvbeam (use 'node')")
            self.joint_tail(c)
            if n in self.clamped:
                raise _err(line, f"clamp {label}: node {n} is already clamped")
            with self.at(line):
                self.b.add_clamp(n)
            self.clamped.add(n)
            self.joints[label] = n
            self.counts["joints"] += 1
            return
        if kind in ("revolutehinge", "sphericalhinge", "revoluterotation"):
            what = f"{a.text} {label}"
            rot_only = kind == "revoluterotation"  # its offsets are optional
            n1, f1 = self.node(c, what)
            o1 = c.pos_rel(f1) if c.is_kw("position") or not rot_only else np.zeros(3)
            R1 = c.rot_rel(f1) if c.is_kw("orientation") else np.eye(3)
            n2, f2 = self.node(c, what)
            o2 = c.pos_rel(f2, (f1, o1)) if c.is_kw("position") or not rot_only else np.zeros(3)
            R2 = c.rot_rel(f2, (f1, R1)) if c.is_kw("orientation") else np.eye(3)
            if c.is_kw("initial theta"):
                c.real("the initial angle")
            if c.peek_kw("friction"):
                raise c.err(f"{what}: friction is not supported by jfvbeam")
            self.joint_tail(c)
            P1, P2 = f1.x + f1.R @ o1, f2.x + f2.R @ o2
            F1, F2 = f1.R @ R1, f2.R @ R2
            scale = max(1.0, np.linalg.norm(P1))
            if kind != "revoluterotation" and np.linalg.norm(P1 - P2) > 1e-9 * scale:
                raise _err(line, f"{what}: the joint points of the two nodes do not coincide "
                                 f"({P1.tolist()} vs {P2.tolist()}); jfvbeam needs a consistent initial configuration")
            if kind != "sphericalhinge" and np.linalg.norm(F1[:, 2] - F2[:, 2]) > 1e-9:
                raise _err(line, f"{what}: the hinge axes (axis 3) of the two nodes are not aligned; jfvbeam needs a "
                                 f"consistent initial configuration")
            pl = (kind != "revoluterotation",) * 3
            rl = (False, False, False) if kind == "sphericalhinge" else (True, True, False)
            self.pending_joints.append(dict(line=line, label=label, a=n1, b=n2, P=P1, F=F1, pl=pl, rl=rl,
                                            drive=None, dtype="angle", daxis=2))
            self.counts["joints"] += 1
            return
        if kind == "totaljoint":
            return self.total_joint(c, label, line)
        raise _err(a.line, f"joint type '{a.text}' is not supported by jfvbeam (supported: clamp, revolute hinge, "
                           f"revolute rotation, spherical hinge, total joint)")

    def joint_tail(self, c):
        while c.more():
            if c.is_kw("output"):
                c.word("yes / no")
            else:
                c.finish()

    def total_joint(self, c, label, line):
        what = f"total joint {label}"
        ends = []
        other = None
        for k in range(2):
            n, fr = self.node(c, what)
            off, Rp, Rr = np.zeros(3), np.eye(3), np.eye(3)
            if c.is_kw("position"):
                off = c.pos_rel(fr, None if other is None else (other[0], other[1]))
            if c.is_kw("position orientation"):
                Rp = c.rot_rel(fr, None if other is None else (other[0], other[2]))
            if c.is_kw("rotation orientation"):
                Rr = c.rot_rel(fr, None if other is None else (other[0], other[3]))
            ends.append((n, fr, off, Rp, Rr))
            other = (fr, off, Rp, Rr)
        pl, pdrv = [False] * 3, None
        rl, rtype, rdrv = [False] * 3, ["angle"] * 3, None
        while c.more():
            if c.is_kw("position constraint"):
                for i in range(3):
                    s, a = c.word("a position constraint status")
                    if s == "inactive":
                        pl[i] = False
                    elif s in ("active", "position", "velocity"):
                        pl[i] = True
                    else:
                        raise _err(a.line, f"{what}: position constraint status '{a.text}' is not supported")
                pdrv = self.vec_drive(c, None, what + " position drive")
            elif c.is_kw("orientation constraint"):
                for i in range(3):
                    s, a = c.word("an orientation constraint status")
                    if s == "inactive":
                        rl[i] = False
                    elif s in ("active", "rotation"):
                        rl[i] = True
                    elif s == "angularvelocity":
                        rl[i], rtype[i] = True, "velocity"
                    else:
                        raise _err(a.line, f"{what}: orientation constraint status '{a.text}' is not supported")
                rdrv = self.vec_drive(c, None, what + " orientation drive")
            elif c.is_kw("output"):
                c.word("yes / no")
            else:
                c.finish()
        (n1, f1, o1, Rp1, Rr1), (n2, f2, o2, Rp2, Rr2) = ends
        P1, P2 = f1.x + f1.R @ o1, f2.x + f2.R @ o2
        Fp1, Fp2, Fr1, Fr2 = f1.R @ Rp1, f2.R @ Rp2, f1.R @ Rr1, f2.R @ Rr2
        if pdrv is not None and any(np.any(v != 0) and d.const != 0.0 for v, d in pdrv):
            raise _err(line, f"{what}: imposed relative displacements are not supported by jfvbeam (drive must be null)")
        if any(pl) and np.linalg.norm(P1 - P2) > 1e-9 * max(1.0, np.linalg.norm(P1)):
            raise _err(line, f"{what}: the joint points of the two nodes do not coincide; jfvbeam needs a consistent "
                             f"initial configuration")
        if 0 < sum(pl) < 3 and np.max(np.abs(Fp1 - Fp2)) > 1e-9:
            raise _err(line, f"{what}: different position orientations of the two nodes are not supported by jfvbeam")
        if any(rl) and np.max(np.abs(Fr1 - Fr2)) > 1e-9:
            raise _err(line, f"{what}: different rotation orientations of the two nodes are not supported by jfvbeam")
        drive, daxis, dtype = None, 2, "angle"
        if rdrv is not None:
            active = [(v, d) for v, d in rdrv if np.any(v != 0) and not (d.const == 0.0)]
            if len(active) > 1:
                raise _err(line, f"{what}: an orientation drive about more than one axis is not supported by jfvbeam")
            if active:
                v, d = active[0]
                ax = np.flatnonzero(np.abs(v) > 0)
                if len(ax) != 1:
                    raise _err(line, f"{what}: the orientation drive must act about one joint axis")
                daxis = int(ax[0])
                if not rl[daxis]:
                    raise _err(line, f"{what}: the orientation drive acts about an inactive axis")
                dtype = rtype[daxis]
                drive = self.scaled_tf(d, float(v[daxis]))
        # an undriven 'angular velocity' status keeps the initial relative orientation: a lock
        if drive is not None and self.static_model and drive.kind != "constant":
            raise _err(line, f"{what}: a time-varying joint drive in a static problem is not supported by jfvbeam")
        # one frame for both kinds of lock
        if 0 < sum(pl) < 3 and (0 < sum(rl) < 3 or drive is not None) and np.max(np.abs(Fp1 - Fr1)) > 1e-9:
            raise _err(line, f"{what}: different position and rotation orientations with partial locks of both "
                             f"kinds are not supported by jfvbeam")
        F = Fp1 if 0 < sum(pl) < 3 else Fr1
        if not any(pl) and not any(rl):
            raise _err(line, f"{what}: constrains nothing")
        self.pending_joints.append(dict(line=line, label=label, a=n1, b=n2, P=P1, F=F, pl=tuple(pl), rl=tuple(rl),
                                        drive=drive, dtype=dtype, daxis=daxis))
        self.counts["joints"] += 1

    def el_force(self, st):
        c = _Cursor(self, st)
        line = c.line
        label = c.integer(f"a {st.desc} label")
        key = label  # forces and couples share MBDyn's force label space
        if key in self.loads:
            raise _err(line, f"{st.desc} {label}: force label {label} already defined")
        kind, a = c.word("absolute / follower")
        if kind not in ("absolute", "follower"):
            raise _err(a.line, f"{st.desc} type '{a.text}' is not supported by jfvbeam (only absolute and follower "
                               f"structural {st.desc}s)")
        n, fr = self.node(c, f"{st.desc} {label}")
        arm = np.zeros(3)
        if c.is_kw("position"):
            arm = c.pos_rel(fr)
        follower = kind == "follower"
        comps = self.vec_drive(c, None if follower else fr, f"{st.desc} {label}", rel=fr if follower else None)
        self.joint_tail(c)
        if st.desc == "force" and not follower and np.linalg.norm(arm) > 0:
            raise _err(line, f"force {label}: an absolute force away from its node (non-null arm) is not supported by "
                             f"jfvbeam")
        ids = []
        for k, (vec, d) in enumerate(comps):
            if st.desc == "force":
                force, couple = vec, (np.cross(arm, vec) if follower else np.zeros(3))
            else:
                force, couple = np.zeros(3), vec
            if self.static_model or d.tf is None:
                amp = d.const if d.const is not None else d.value(self.tf)
                tf = None
            else:
                amp, tf = 1.0, d.tf
            lid = (st.desc, label) if len(comps) == 1 else (st.desc, label, "xyz"[int(np.argmax(np.abs(vec)))])
            with self.at(line):
                self.b.add_force(n, force=amp * force, couple=amp * couple, follower=follower, load_id=lid,
                                 time_function=tf)
            ids.append(lid)
        self.loads[key] = tuple(ids)
        self.counts["forces"] += 1

    def el_gravity(self, st):
        c = _Cursor(self, st)
        line = c.line
        if self.gravity is not None:
            raise _err(line, "gravity is defined twice")
        if c.peek_kw("central"):
            raise c.err("'central' gravity is not supported by jfvbeam (only uniform)")
        c.is_kw("uniform")
        comps = self.vec_drive(c, None, "gravity")
        self.joint_tail(c)
        g = np.zeros(3)
        for vec, d in comps:
            if d.const is None:
                raise _err(line, f"gravity: a time-varying gravity ('{d.text}') is not supported by jfvbeam")
            g = g + d.const * vec
        with self.at(line):
            self.b.set_gravity(g)
        self.gravity = g

    # -- drives ------------------------------------------------------------------------
    def const_drive(self, c, what):
        d = self.drive(c)
        if d.const is None:
            raise c.err(f"{what}: a time-varying value ('{d.text}') is not supported by jfvbeam")
        return d.const

    def vec_drive(self, c, rf_abs, what, rel=None):
        """MBDyn template drive of a Vec3: list of (vector, scalar drive)."""
        if c.is_kw("null"):
            return [(np.zeros(3), _Drive(lambda t: 0.0, None, 0.0, "null"))]
        if c.is_kw("component"):
            out = []
            for k in range(3):
                e = np.zeros(3)
                e[k] = 1.0
                if c.is_kw("inactive", "null"):
                    continue
                out.append((e, self.drive(c)))
            return out or [(np.zeros(3), _Drive(lambda t: 0.0, None, 0.0, "null"))]
        if c.peek_kw("array", "unit vector"):
            raise c.err(f"{what}: template drive '{c.peek_text()}' is not supported by jfvbeam")
        c.is_kw("single")
        if rel is not None:
            vec = c.vec_rel(rel)
        elif rf_abs is not None:
            vec = c.vec_abs(rf_abs)
        else:
            vec = c.vec3()
        return [(vec, self.drive(c))]

    def scaled_tf(self, d, s):
        from .timefunctions import TimeFunction, constant

        if d.tf is None:
            return constant(s * d.const)
        kind, p = d.tf
        p = np.array(p, float)
        if kind in ("ramp", "cosine"):
            p[2:] *= s
        elif kind == "step":
            p[1:] *= s
        elif kind == "sine":
            p[0] *= s
            p[3] *= s
        elif kind == "table":
            n = p.size // 2
            p[n:] *= s
        elif kind == "constant":
            p *= s
        return TimeFunction(kind, p)

    def drive(self, c):
        from . import timefunctions as tfn

        line = c.line
        t0g = self.t0
        tend = self.tf

        def shift(t):  # MBDyn time -> jfvbeam time
            return t - t0g

        def const(v, text):
            return _Drive(lambda t, v=v: v, None, float(v), text)

        if c.is_number():
            return const(c.real(), "const")
        name, a = c.word("a drive")
        if name == "const":
            return const(c.real("the constant value"), "const")
        if name in ("null", "zero"):
            return const(0.0, name)
        if name in ("one", "unit"):
            return const(1.0, name)
        if name == "reference":
            label = c.integer("a drive caller label")
            if label not in self.drives:
                raise _err(a.line, f"drive caller {label} is undefined")
            return self.drives[label]
        if tend is None:
            raise _err(a.line, f"drive '{a.text}': the final time must be set (problem block) before a time-varying "
                               f"drive")
        if name in ("time", "linear"):
            c0, c1 = (0.0, 1.0) if name == "time" else (c.real("the constant coefficient"), c.real("the slope"))
            f = lambda t: c0 + c1 * t  # noqa: E731
            return _Drive(f, tfn.ramp(0.0, shift(tend), f(t0g), f(tend)), None, name)
        if name == "ramp":
            slope = c.real("the slope")
            ti = c.real("the initial time")
            forever = c.is_kw("forever")
            te = None if forever else c.real("the final time")
            y0 = c.real("the initial value")
            te_eff = te if te is not None else max(tend, ti)
            if te is not None and te < ti:
                raise _err(a.line, "ramp drive: final time before initial time")
            f = lambda t: y0 + slope * (min(max(t, ti), te_eff) - ti)  # noqa: E731
            if te_eff <= ti:  # no ramp within the analysed interval (or a zero-length one)
                return const(y0, name)
            return _Drive(f, tfn.ramp(shift(ti), shift(te_eff), y0, y0 + slope * (te_eff - ti)), None, name)
        if name == "step":
            ti = c.real("the step time")
            ys = c.real("the step value")
            y0 = c.real("the initial value")
            f = lambda t: y0 if t < ti else ys  # noqa: E731
            return _Drive(f, tfn.step(shift(ti), y0, ys), None, name)
        if name in ("cosine", "sine"):
            ti = c.real("the initial time")
            om = c.real("the angular velocity")
            A = c.real("the amplitude")
            if c.is_kw("half"):
                n = "half"
            elif c.is_kw("forever"):
                n = "forever"
            elif c.is_kw("one"):
                n = "one"
            else:
                n = c.integer("the number of cycles")
            y0 = c.real("the initial value")
            if name == "cosine" and n == "half":
                te = ti + math.pi / om
                f = lambda t: y0 + A * (1 - math.cos(om * (min(max(t, ti), te) - ti)))  # noqa: E731
                return _Drive(f, tfn.cosine(shift(ti), shift(te), y0, y0 + 2 * A), None, name)
            if n == "forever" and ti <= t0g:
                if name == "cosine":  # y0 + A (1 - cos(w (t - ti))) = y0 + A + A sin(w t - w ti - pi/2)
                    f = lambda t: y0 + A * (1 - math.cos(om * (t - ti)))  # noqa: E731
                    tf = tfn.sine(A, om, om * (t0g - ti) - math.pi / 2, y0 + A)
                else:
                    f = lambda t: y0 + A * math.sin(om * (t - ti))  # noqa: E731
                    tf = tfn.sine(A, om, om * (t0g - ti), y0)
                return _Drive(f, tf, None, name)
            raise _err(a.line, f"{name} drive: only '{'half' if name == 'cosine' else ''}"
                               f"{' or ' if name == 'cosine' else ''}forever' starting at or before the initial time "
                               f"has a jfvbeam time function")
        if name == "piecewiselinear":
            npts = c.integer("the number of points")
            pts = [(c.real("a time"), c.real("a value")) for _ in range(npts)]
            ts, ys = np.array(pts).T if npts else (np.zeros(0), np.zeros(0))
            with self.at(a.line):
                tf = tfn.table(ts - t0g, ys)
            return _Drive(lambda t: float(np.interp(t, ts, ys)), tf, None, name)
        raise _err(a.line, f"drive '{a.text}' is not supported by jfvbeam (supported: const, null, one, time, linear, "
                           f"ramp, step, cosine, sine, piecewise linear, reference)")

    # -- finish ------------------------------------------------------------------------
    def finalize(self):
        for jd in self.pending_joints:
            # jfvbeam's drive turns side a relative to side b; MBDyn's imposes node 2 relative
            # to node 1: side a = node 2.  A clamped node becomes the ground.
            n1, n2, line, label = jd["a"], jd["b"], jd["line"], jd["label"]
            if n1 in self.clamped and n2 in self.clamped:
                raise _err(line, f"joint {label}: both nodes are clamped (redundant constraint)")
            a, b, sign = n2, n1, 1.0
            if n2 in self.clamped:
                a, b, sign = n1, None, -1.0
            elif n1 in self.clamped:
                b = None
            drv = jd["drive"]
            if drv is not None:
                drv = self.scaled_tf(_Drive(None, drv, None, ""), sign)
            jid = ("joint", label)
            with self.at(line):
                self.b.add_joint(jid, a, b, position=jd["P"], frame=jd["F"], position_lock=jd["pl"],
                                 rotation_lock=jd["rl"], drive=drv, drive_axis=jd["daxis"], drive_type=jd["dtype"])
            self.joints[label] = jid
        for key, (n, line) in self.declared.items():
            have = self.counts.get(key, 1 if self.gravity is not None else 0)
            if key == "gravity":
                continue
            if n != have:
                names = {"nodes": "structural nodes", "bodies": "rigid bodies", "joints": "joints", "beams": "beams",
                         "forces": "forces"}
                raise _err(line, f"control data declares {n} {names[key]}, the deck defines {have}")
        if self.tf is None or self.dt is None:
            raise _err(self.statements[-1].line, "the problem block needs 'final time' and 'time step'")
        if not self.tf > self.t0:
            raise _err(self.statements[-1].line, f"final time {self.tf} is not after the initial time {self.t0}")
        n_steps = int(round((self.tf - self.t0) / self.dt))
        if abs(n_steps * self.dt - (self.tf - self.t0)) > 1e-9 * (self.tf - self.t0):
            raise _err(self.dt_line, f"time step {self.dt} does not divide the interval from {self.t0} to {self.tf} into "
                                     f"whole steps (jfvbeam ends exactly at the final time)")
        try:
            model, params = self.b.build(beam_inertia="lumped")
        except ModelError as e:
            raise MBDynImportError(f"{self.source}: building the model: {e}") from None
        problem = "eigenanalysis" if self.eigen is not None else ("static" if self.static_model else "dynamic")
        return MBDynModel(
            model=model, params=params, nodes={k: k for k in self.frames}, beams=dict(self.beams),
            bodies=dict(self.bodies), joints=dict(self.joints), loads=dict(self.loads), problem=problem,
            initial_time=float(self.t0), final_time=float(self.tf), time_step=float(self.dt), method=self.method,
            rho_inf=float(self.rho), max_iterations=int(self.max_it), tolerance=self.tol,
            eigen=dict(self.eigen or {}), save_every=int(self.save_every),
            variables={k: v for k, (v, _) in self.vars.items()}, source=self.source,
            static_model=self.static_model, n_steps=max(n_steps, 1), references=dict(self.refs))


def load(path_or_text) -> MBDynModel:
    """Read an MBDyn input deck (a file path, or the deck's text) into an :class:`MBDynModel`.

    Raises :class:`MBDynImportError` (a :class:`~jfvbeam.ModelError`) naming the line of
    the first statement jfvbeam does not support.
    """
    s = os.fspath(path_or_text) if isinstance(path_or_text, os.PathLike) else path_or_text
    if not isinstance(s, str):
        raise TypeError("load() takes a path or the text of an MBDyn deck")
    if "\n" not in s and ";" not in s and os.path.exists(s):
        with open(s) as f:
            text = f.read()
        source = s
    elif "\n" not in s and ";" not in s:
        raise FileNotFoundError(s)
    else:
        text, source = s, "<text>"
    return _Deck(text, source).read()
