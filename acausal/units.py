"""SI dimensions of Modelica unit strings, and a dimensional check of a flat model's equations.

Unit strings use Modelica's syntax: factors joined by ``.``, one ``/`` (or parentheses),
integer exponents written after the symbol: ``"N.m"``, ``"kg.m2"``, ``"m/s2"``, ``"N.s/m"``,
``"rad/s"``, ``"1"``. Only the *dimension* matters for the check (``mm`` and ``km`` are both
lengths); angles (``rad``, ``deg``, ``rev``) are dimensionless, as in SI.

:func:`check_units` walks every equation of a :class:`~acausal.flat.FlatModel` and raises
:class:`~acausal.errors.UnitError` naming the component, the equation and the two units that
do not agree. Numeric literals adapt: ``0 == a + b`` and ``s - L/2`` are fine whatever the
units of ``a`` and ``L``. Signals whose connector declares no unit (``"1"``, the default of
``RealInput``/``RealOutput``) are of unknown dimension and are not checked.
"""

import re
from fractions import Fraction

import casadi as ca
import numpy as np

from .errors import UnitError
from .flat import Origin
from .variable import named_text, quantity_of, time

__all__ = ["Dimension", "DIMENSIONLESS", "parse_unit", "dimension_of", "check_units"]

_BASE = ("kg", "m", "s", "A", "K", "mol", "cd")


class Dimension:
    """A product of powers of the seven SI base dimensions (rational exponents).

    Supports ``*``, ``/``, ``**`` with a number, ``==`` and hashing. ``str()`` gives a
    Modelica unit string in base units, with the usual derived name in parentheses when there
    is one (``"kg.m/s2 (N)"``).
    """

    __slots__ = ("exponents", "__weakref__")
    # Instances are interned, so that results of operations can be cached by identity: the
    # check runs over every equation of large models.
    _interned = {}
    _results = {}

    def __new__(cls, exponents=()):
        exps = tuple(Fraction(e) for e in exponents)
        exps = exps + (Fraction(0),) * (len(_BASE) - len(exps))
        self = cls._interned.get(exps)
        if self is None:
            self = super().__new__(cls)
            self.exponents = exps
            cls._interned[exps] = self
        return self

    @classmethod
    def base(cls, symbol):
        """The dimension of one SI base unit, e.g. ``Dimension.base("m")``."""
        return cls(tuple(int(b == symbol) for b in _BASE))

    def _cached(self, op, other, compute):
        key = (op, id(self), id(other) if isinstance(other, Dimension) else other)
        hit = Dimension._results.get(key)
        if hit is None:
            hit = Dimension._results[key] = Dimension(compute())
        return hit

    def __mul__(self, other):
        return self._cached("*", other, lambda: (
            a + b for a, b in zip(self.exponents, other.exponents, strict=True)))

    def __truediv__(self, other):
        return self._cached("/", other, lambda: (
            a - b for a, b in zip(self.exponents, other.exponents, strict=True)))

    def __pow__(self, k):
        k = Fraction(k).limit_denominator(1000)
        return self._cached("**", k, lambda: (a * k for a in self.exponents))

    def __eq__(self, other):
        return self is other

    def __hash__(self):
        return id(self)

    @property
    def is_dimensionless(self):
        return not any(self.exponents)

    def base_string(self):
        """The dimension in SI base units, Modelica syntax (``"kg.m/s2"``, ``"1"``)."""
        def factors(sign):
            out = []
            for sym, e in zip(_BASE, self.exponents, strict=True):
                e = e * sign
                if e > 0:
                    out.append(sym if e == 1 else f"{sym}{_exp(e)}")
            return ".".join(out)
        num, den = factors(1), factors(-1)
        if not den:
            return num or "1"
        return f"{num or '1'}/{den}" if "." not in den else f"{num or '1'}/({den})"

    def __str__(self):
        base = self.base_string()
        named = _NAMED.get(self)
        return f"{base} ({named})" if named and named != base else base

    def __repr__(self):
        return f"Dimension({self.base_string()!r})"


def _exp(e):
    return str(e.numerator) if e.denominator == 1 else f"({e})"


DIMENSIONLESS = Dimension()
_L, _M, _T = Dimension.base("m"), Dimension.base("kg"), Dimension.base("s")
_I, _TH, _N, _J = (Dimension.base(b) for b in ("A", "K", "mol", "cd"))
_FORCE = _M * _L / _T ** 2
_ENERGY = _FORCE * _L
_POWER = _ENERGY / _T
_VOLT = _POWER / _I

#: Unit symbols (without prefix) -> dimension.
_SYMBOLS = {
    "1": DIMENSIONLESS, "m": _L, "g": _M, "s": _T, "A": _I, "K": _TH, "mol": _N, "cd": _J,
    "rad": DIMENSIONLESS, "deg": DIMENSIONLESS, "rev": DIMENSIONLESS, "sr": DIMENSIONLESS,
    "N": _FORCE, "J": _ENERGY, "W": _POWER, "Pa": _FORCE / _L ** 2, "bar": _FORCE / _L ** 2,
    "Hz": DIMENSIONLESS / _T, "rpm": DIMENSIONLESS / _T, "min": _T, "h": _T, "d": _T,
    "l": _L ** 3, "L": _L ** 3, "C": _I * _T, "V": _VOLT, "Ohm": _VOLT / _I, "S": _I / _VOLT,
    "F": _I * _T / _VOLT, "H": _VOLT * _T / _I, "Wb": _VOLT * _T, "T": _VOLT * _T / _L ** 2,
    "degC": _TH, "degF": _TH, "lm": _J, "lx": _J / _L ** 2,
}
_PREFIXES = ("da", "Y", "Z", "E", "P", "T", "G", "M", "k", "h", "d", "c", "m", "u", "n",
             "p", "f", "a", "z", "y")
_NAMED = {_FORCE: "N", _ENERGY: "N.m", _POWER: "W", _FORCE / _L ** 2: "Pa"}

_TOKEN = re.compile(r"\s*(?:(\()|(\))|([./])|([A-Za-z]+|1)([+-]?\d+)?)")
_CACHE = {}


def parse_unit(text):
    """The :class:`Dimension` of a Modelica unit string.

    Raises
    ------
    UnitError
        When the string is not a unit expression or names an unknown unit symbol.
    """
    if text is None or text.strip() == "":
        return DIMENSIONLESS
    hit = _CACHE.get(text)
    if hit is not None:
        return hit
    tokens, pos = [], 0
    while pos < len(text):
        mt = _TOKEN.match(text, pos)
        if not mt or mt.end() == pos:
            raise UnitError(f"unit {text!r}: cannot read {text[pos:]!r}")
        pos = mt.end()
        if mt.group(4):
            tokens.append(("sym", _symbol(mt.group(4), text) ** int(mt.group(5) or 1)))
        elif mt.group(3) or mt.group(1) or mt.group(2):
            tokens.append(("op", mt.group(1) or mt.group(2) or mt.group(3)))
    dim, k = _expression(tokens, 0, text)
    if k != len(tokens):
        raise UnitError(f"unit {text!r}: unexpected {tokens[k][1]!r}")
    _CACHE[text] = dim
    return dim


def _symbol(name, text):
    if name in _SYMBOLS:
        return _SYMBOLS[name]
    for p in _PREFIXES:
        if name.startswith(p) and name[len(p):] in _SYMBOLS and name[len(p):] != "1":
            return _SYMBOLS[name[len(p):]]
    raise UnitError(f"unit {text!r}: unknown unit symbol {name!r}")


def _expression(tokens, k, text):
    """product ("/" product)* where "." binds tighter than "/" (Modelica: a.b/c.d)."""
    dim, k = _product(tokens, k, text)
    while k < len(tokens) and tokens[k] == ("op", "/"):
        den, k = _product(tokens, k + 1, text)
        dim = dim / den
    return dim, k


def _product(tokens, k, text):
    dim, k = _factor(tokens, k, text)
    while k < len(tokens) and tokens[k] == ("op", "."):
        f, k = _factor(tokens, k + 1, text)
        dim = dim * f
    return dim, k


def _factor(tokens, k, text):
    if k >= len(tokens):
        raise UnitError(f"unit {text!r}: incomplete")
    kind, value = tokens[k]
    if kind == "sym":
        return value, k + 1
    if value == "(":
        dim, k = _expression(tokens, k + 1, text)
        if k >= len(tokens) or tokens[k] != ("op", ")"):
            raise UnitError(f"unit {text!r}: missing ')'")
        return dim, k + 1
    raise UnitError(f"unit {text!r}: unexpected {value!r}")


# -- equation check -------------------------------------------------------------------------

class _Const:
    """A numeric literal: dimensionless as a factor, any dimension as a term."""


class _Unknown:
    """A signal of undeclared unit: anything goes."""


CONST, UNKNOWN = _Const(), _Unknown()


def dimension_of(quantity):
    """The Dimension of a :class:`~acausal.variable.Quantity`, or None when undeclared.

    Signals take the unit of their connector (``RealInput(unit="N")``); a signal left at the
    default unit ``"1"`` has no declared unit (MSL blocks are unit-agnostic). Derivatives have
    the unit of their base quantity per second.
    """
    if quantity.kind == "der":
        base = dimension_of(quantity.base)
        return None if base is None else base / _T
    if quantity.kind == "signal":
        unit = getattr(quantity.owner, "unit", "1")
        return None if unit in (None, "", "1") else parse_unit(unit)
    return parse_unit(quantity.decl.unit)


class _Mismatch(Exception):
    def __init__(self, node, left, right, why):
        super().__init__(why)
        self.node, self.left, self.right, self.why = node, left, right, why


_SAME = {ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_FMIN: "fmin", ca.OP_FMAX: "fmax",
         ca.OP_LT: "<", ca.OP_LE: "<=", ca.OP_EQ: "==", ca.OP_NE: "!=", ca.OP_ATAN2: "atan2",
         ca.OP_HYPOT: "hypot", ca.OP_FMOD: "fmod", ca.OP_REMAINDER: "remainder",
         ca.OP_COPYSIGN: "copysign"}
_BOOLEAN = {ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE, ca.OP_AND, ca.OP_OR, ca.OP_NOT}
_DIMENSIONLESS_ARG = {
    ca.OP_SIN: "sin", ca.OP_COS: "cos", ca.OP_TAN: "tan", ca.OP_ASIN: "asin",
    ca.OP_ACOS: "acos", ca.OP_ATAN: "atan", ca.OP_SINH: "sinh", ca.OP_COSH: "cosh",
    ca.OP_TANH: "tanh", ca.OP_ASINH: "asinh", ca.OP_ACOSH: "acosh", ca.OP_ATANH: "atanh",
    ca.OP_EXP: "exp", ca.OP_LOG: "log", ca.OP_EXPM1: "expm1", ca.OP_LOG1P: "log1p",
    ca.OP_ERF: "erf", ca.OP_ERFINV: "erfinv"}
_SAME_AS_ARG = {ca.OP_NEG, ca.OP_TWICE, ca.OP_FABS, ca.OP_FLOOR, ca.OP_CEIL, ca.OP_ASSIGN}


def _show(d):
    if d is CONST:
        return "a number"
    return "unknown" if d is UNKNOWN else str(d)


def _unify(a, b, node, op):
    """The common dimension of two terms (add, sub, compare)."""
    if a is CONST or a is UNKNOWN:
        return b if b is not CONST else a
    if b is CONST or b is UNKNOWN:
        return a
    if a != b:
        raise _Mismatch(node, a, b, f"{op!r} of quantities in {_show(a)} and {_show(b)}")
    return a


def _dimensionless(a, node, fname):
    if isinstance(a, Dimension) and not a.is_dimensionless:
        raise _Mismatch(node, a, DIMENSIONLESS,
                        f"{fname}() of a quantity in {a} (its argument must be dimensionless)")


def _dimension(expr, dims):
    """Dimension of a scalar SX expression, walking its tree (used to explain a mismatch)."""
    memo = {}
    stack = [(expr, False)]
    while stack:
        e, ready = stack.pop()
        h = e.element_hash()
        if h in memo:
            continue
        if e.is_constant():
            memo[h] = CONST
            continue
        if e.is_symbolic():
            memo[h] = dims(e)
            continue
        deps = [e.dep(i) for i in range(e.n_dep())]
        if not ready:
            stack.append((e, True))
            stack.extend((d, False) for d in deps if d.element_hash() not in memo)
            continue
        exponent = (float(ca.evalf(deps[1])) if len(deps) == 2 and not ca.symvar(deps[1])
                    else None)
        memo[h] = _combine(e.op(), [memo[d.element_hash()] for d in deps], exponent, e)
    return memo[expr.element_hash()]


class _Undecided(Exception):
    """The fast scan cannot decide an equation; it is walked as a tree instead."""


def _combine(op, args, exponent, node):
    """Dimension of one operation from the dimensions of its arguments."""
    if op in _SAME:
        d = _unify(args[0], args[1], node, _SAME[op])
        if op in _BOOLEAN:
            return CONST
        return DIMENSIONLESS if op == ca.OP_ATAN2 and d is not CONST else d
    if op in _BOOLEAN or op == ca.OP_SIGN:
        return CONST
    if op in _SAME_AS_ARG:
        return args[0]
    if op in _DIMENSIONLESS_ARG:
        _dimensionless(args[0], node, _DIMENSIONLESS_ARG[op])
        return CONST if args[0] is CONST else DIMENSIONLESS
    if op in (ca.OP_MUL, ca.OP_DIV):
        a, b = args
        if a is UNKNOWN or b is UNKNOWN:
            return UNKNOWN
        if a is CONST and b is CONST:
            return CONST
        a = DIMENSIONLESS if a is CONST else a
        b = DIMENSIONLESS if b is CONST else b
        return a * b if op == ca.OP_MUL else a / b
    if op in (ca.OP_INV, ca.OP_SQ, ca.OP_SQRT):
        if args[0] is CONST or args[0] is UNKNOWN:
            return args[0]
        return args[0] ** {ca.OP_INV: -1, ca.OP_SQ: 2, ca.OP_SQRT: Fraction(1, 2)}[op]
    if op in (ca.OP_POW, ca.OP_CONSTPOW):
        base, expo = args
        _dimensionless(expo, node, "the exponent of pow")
        if base is CONST or base is UNKNOWN:
            return base
        if exponent is None:
            if node is None:
                raise _Undecided()
            _dimensionless(base, node, "pow with a variable exponent: the base of pow")
            return DIMENSIONLESS
        return base ** exponent
    if op == ca.OP_IF_ELSE_ZERO:
        return args[1]
    return UNKNOWN  # operations without a dimensional rule are not checked


def _first_failure(equations, dims):
    """Index of the first equation that may be inconsistent, or None.

    One casadi Function over all equations is scanned instruction by instruction: shared
    subexpressions are visited once and the loop makes few calls into casadi, which keeps
    the check near-linear and fast on large models. Suspect equations are re-walked by
    :func:`_dimension` to explain the mismatch.
    """
    if not equations:
        return None
    g = ca.vertcat(*equations)
    syms = ca.symvar(g)
    f = ca.Function("units", [ca.vertcat(*syms)] if syms else [], [g])
    inputs = [dims(s) for s in syms]
    work, value = {}, {}
    first = None
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        out = f.instruction_output(k)
        if op == ca.OP_OUTPUT:
            if work[f.instruction_input(k)[0]] is None:
                first = out[1] if first is None else min(first, out[1])
            continue
        if op == ca.OP_INPUT:
            work[out[0]] = inputs[f.instruction_input(k)[1]]
            value.pop(out[0], None)
            continue
        if op == ca.OP_CONST:
            work[out[0]] = CONST
            value[out[0]] = f.instruction_constant(k)
            continue
        if op == ca.OP_CALL:
            # External functions (imported FMUs) carry no unit information of their own.
            for o in out:
                if o >= 0:
                    work[o] = UNKNOWN
                    value.pop(o, None)
            continue
        ins = f.instruction_input(k)
        args = [work[i] for i in ins]
        if any(a is None for a in args):
            work[out[0]] = None
            continue
        exponent = value.get(ins[1]) if len(ins) == 2 and args[1] is CONST else None
        try:
            work[out[0]] = _combine(op, args, exponent, None)
        except (_Mismatch, _Undecided):
            work[out[0]] = None
        value.pop(out[0], None)
    return first


def _or_unknown(q):
    # Causal blocks are generic in the unit of the signal they carry (as MSL's Real
    # signals): their dimensionless parameters take whatever unit the signal has.
    if getattr(q.owner, "unit_generic", False) and q.decl.unit == "1":
        return UNKNOWN
    try:
        d = dimension_of(q)
    except UnitError as exc:
        raise UnitError(f"{q.path}: {exc}") from None
    return UNKNOWN if d is None else d


def _check_declared(quantities):
    """Raise UnitError for a quantity whose unit string cannot be read.

    Quantities of one declaration share their unit: each kind of quantity is read once.
    """
    seen = set()
    for q in quantities:
        base = q.base if q.base is not None else q
        key = (q.kind, q.decl, type(q.owner), base.kind, base.decl,
               getattr(base.owner, "unit", None))
        if key not in seen:
            seen.add(key)
            _or_unknown(q)


def _checked_rows(flat):
    """Mask of the equations to check.

    Copies of a template have the template's units (the written one is checked), and the
    equations of an acausal connection set relate quantities of one declared unit
    (``connect`` requires equal connector signatures); signal sets carry the units of
    their connectors and are checked.
    """
    mask = ~flat.template_copies()
    rows = flat.connections
    if rows is not None and len(rows.rows):
        signal = np.fromiter((q.kind == "signal" for q in flat.variables), dtype=bool,
                             count=len(flat.variables))
        counts = np.diff(rows.indptr)
        with_signal = np.zeros(len(rows.rows), dtype=bool)
        with_signal[np.repeat(np.arange(len(rows.rows)), counts)[signal[rows.cols]]] = True
        mask[rows.rows[~with_signal]] = False
    return mask


def check_units(flat):
    """Check every equation of a FlatModel for dimensional consistency.

    Parameters
    ----------
    flat : acausal.flat.FlatModel

    Raises
    ------
    UnitError
        Naming the component (or connection), the equation and the two units that disagree,
        e.g. ``unit mismatch in mass, equation 5: 0 = (m*v)-(flange_a.f+flange_b.f): '-' of
        quantities in kg.m/s and kg.m/s2 (N)``.
    """
    cache = {}

    def dims(sym):
        h = sym.element_hash()
        if h not in cache:
            q = quantity_of(sym)
            if q is None:
                cache[h] = _T if ca.is_equal(sym, time) else UNKNOWN
            else:
                cache[h] = _or_unknown(q)
        return cache[h]

    _check_declared(flat.variables + flat.parameters + flat.bound_parameters + flat.inputs
                    + flat.derivatives())
    rows = np.nonzero(_checked_rows(flat))[0]
    residuals = flat.residuals
    equations = ca.vertsplit(residuals[rows.tolist()]) if len(rows) else []
    # Alike bindings (a composite in a loop) have alike units: each kind (the bound
    # declaration, the expression, the declarations of the parameters it uses) is checked
    # once. The parameters each binding uses: one sparsity pattern for all of them.
    kinds = {}
    if flat.bound_parameters:
        column = ca.vertcat(*[q.binding for q in flat.bound_parameters])
        rowind, cols = ca.jacobian_sparsity(column, flat.parameter_symbols).get_crs()
        decls = [id(q.decl) for q in flat.parameters]
        for k, (q, path) in enumerate(zip(flat.bound_parameters, flat.bound_paths, strict=True)):
            key = (id(q.decl), str(q.binding),
                   tuple(decls[c] for c in cols[rowind[k]:rowind[k + 1]]))
            kinds.setdefault(key, (q, path))
    bindings = [q.sym - q.binding for q, _ in kinds.values()]
    binding_origins = [Origin(path.rsplit(".", 1)[0], f"{path} = {named_text(q.binding, '')}")
                       for q, path in kinds.values()]
    # Bindings first: a mismatch there also breaks the equations that use them.
    groups = ((bindings, range(len(bindings)), binding_origins, "binding"),
              (equations, rows, flat.origins, "equation"),
              (flat.initial_equations, range(len(flat.initial_equations)),
               flat.initial_origins, "initial equation"))
    for equations, rows, origins, label in groups:
        offset = 0
        while True:
            bad = _first_failure(equations[offset:], dims)
            if bad is None:
                break
            bad += offset
            try:
                _dimension(equations[bad], dims)
            except _Mismatch as mismatch:
                row = rows[bad]
                where = origins[row].where
                k = sum(1 for o in origins[:row + 1] if o.where == where)
                raise _error(equations[bad], origins[row], f"{label} {k}", mismatch) from None
            offset = bad + 1  # the scan was unsure, the tree walk found no mismatch


def _error(eq, origin, label, mismatch):
    root = "" if origin.where.startswith("connect(") else origin.where
    where = f"{origin.where}: {origin.text}" if origin.text else f"{origin.where}, {label}"
    part = "" if mismatch.node is eq else f" (in {named_text(mismatch.node, root)})"
    return UnitError(f"unit mismatch in {where}: 0 = {named_text(eq, root)}{part}: "
                     f"{mismatch.why}")
