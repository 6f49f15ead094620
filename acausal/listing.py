"""Lists of names and equations in messages: the first few, then how many more.

Error messages name what they are about (``mass.s, spring.f and 3 more``) without growing
with the model: every pass that reports a set of variables or equations lists it here.
"""

from .variable import named_text

__all__ = ["MAX_LISTED", "listing", "quantity_listing", "equation_listing", "named_equation"]

#: How many items a message lists before "and N more".
MAX_LISTED = 12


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
    return f"{origin.where}: 0 = {named_text(residual)}"
