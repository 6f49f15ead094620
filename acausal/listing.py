"""Lists of names and equations in messages: the first few, then how many more.

Error messages name what they are about (``mass.s, spring.f and 3 more``) without growing
with the model: every pass that reports a set of variables or equations lists it here.
"""

import casadi as ca

from .variable import named_text, quantity_of

__all__ = ["MAX_LISTED", "listing", "quantity_listing", "equation_listing", "named_equation",
           "expression_text"]

#: How many items a message lists before "and N more".
MAX_LISTED = 12

#: Longest expression text written out in full (longer ones keep casadi's ``@1`` form).
_MAX_TEXT = 400


def listing(names, most=MAX_LISTED):
    """``"a, b, c and 2 more"``: up to ``most`` names, then how many more."""
    more = len(names) - most
    return ", ".join(names[:most]) + (f" and {more} more" if more > 0 else "")


def quantity_listing(quantities, most=MAX_LISTED):
    """:func:`listing` of the hierarchical paths of ``quantities``."""
    return listing([q.path for q in quantities], most)


def equation_listing(equations, origins, rows, most=MAX_LISTED):
    """The equations ``rows`` of ``equations`` as their origins describe them (where they
    come from, and the equation), separated by ``;``."""
    shown = [origins[r].describe(equations[r]) for r in rows[:most]]
    more = len(rows) - most
    return "; ".join(shown) + (f"; and {more} more" if more > 0 else "")


def named_equation(origin, residual):
    """One equation as :meth:`Origin.describe` gives it, but a residual printed with the
    component-qualified names of its variables (``pos: 0 = pos.v``, not ``pos: 0 = v``)."""
    if origin.text or residual is None:
        return origin.describe(residual)
    return f"{origin.where}: 0 = {expression_text(residual)}"


def expression_text(expr):
    """A scalar casadi expression as text, its variables named by their hierarchical paths
    and its shared subexpressions written out where they are used (casadi prints
    ``@1=(6.28*f), (a-(b*@1))``); casadi's form when written out it would be long."""
    out = _written(expr, [0], 0)
    return out if out is not None else named_text(expr)


def _written(e, length, depth):
    """Text of ``e``, or None past ``_MAX_TEXT`` characters or a deep nesting;
    ``length`` accumulates the characters written so far."""
    if length[0] > _MAX_TEXT or depth > 100:
        return None
    if e.is_symbolic():
        q = quantity_of(e)
        text = e.name() if q is None else q.path   # time, or a symbol of no quantity
    elif e.is_constant() or e.n_dep() == 0:
        text = str(e)
    else:
        args = [_written(e.dep(i), length, depth + 1) for i in range(e.n_dep())]
        if None in args:
            return None
        text = ca.print_operator(e, args)
    length[0] += len(text)
    return text
