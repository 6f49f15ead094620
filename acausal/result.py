"""Result of a simulation: time and every variable by hierarchical name."""

import numpy as np

from .atomic import atomic_path

__all__ = ["Result"]


class Result:
    """Trajectories of a simulation.

    ``res.time`` is the time grid; ``res["mass.s"]`` the values of a variable on it (any
    variable of the model, aliases and parameters included). ``res.names`` lists them.

    Parameters
    ----------
    time : numpy.ndarray
    names : list of str
    values : numpy.ndarray, shape (len(time), len(names)), or a callable returning it
        A callable is evaluated on first access (simulate() computes the variables from the
        state trajectories only when they are read).
    info : dict of str -> VariableInfo, optional
        Units and descriptions.
    parameters : dict of str -> float, optional
        Parameter values of the run (also available by name, as constants).
    events : list of float, optional
        Times of the events handled during the run.
    statistics : dict, optional
        Of the model's reduction and the run.
    index : dict of str -> int, optional
        Column of each name (built from ``names`` when not given).
    column : callable, optional
        ``column(k)``: the values of variable ``k`` alone. While ``values`` is a callable
        that has not been called, reading a variable computes that variable only (all of a
        10,000-mass chain's 210,000 variables at 501 points take 840 MB and seconds), for
        the first few variables read (4, or a hundredth of them); then all at once.
    """

    def __init__(self, time, names, values, info=None, parameters=None, events=None,
                 statistics=None, index=None, column=None):
        self.time = np.asarray(time, dtype=float)
        self.names = list(names)
        # ``index`` (name -> column), when the caller has it, saves building it per result.
        self._index = index if index is not None else {n: k for k, n in enumerate(self.names)}
        self._values = values if callable(values) else self._shaped(values)
        self._column = column if callable(values) else None
        self._columns = {}   # variables computed one by one, by column
        # Shared, not copied: a large model's table has hundreds of thousands of entries.
        self.info = info if info is not None else {}
        self.parameters = dict(parameters or {})
        self.events = list(events or [])
        self.statistics = dict(statistics or {})

    def _shaped(self, values):
        return np.asarray(values, dtype=float).reshape(len(self.time), len(self.names))

    @property
    def values(self):
        """All variables, array of shape (len(time), len(names))."""
        if callable(self._values):
            self._values = self._shaped(self._values())
            # Both closures go: a computed Result pickles (sweeps ship them as arrays).
            self._column = None
            self._columns.clear()
        return self._values

    def __getitem__(self, name):
        if name == "time":
            return self.time
        k = self._index.get(name)
        if k is not None:
            # One by one while that costs less than all at once: a few columns, or a
            # hundredth of them.
            if (self._column is None or not callable(self._values)
                    or len(self._columns) >= max(4, len(self.names) // 100)):
                return self.values[:, k]
            if k not in self._columns:
                self._columns[k] = np.asarray(self._column(k), dtype=float).reshape(
                    self.time.shape)
            return self._columns[k]
        if name in self.parameters:
            return np.full(self.time.shape, self.parameters[name])
        close = [n for n in self.names if name.split(".")[-1] in n][:8]
        hint = f"; similar: {', '.join(close)}" if close else ""
        raise KeyError(f"{name!r} is not a variable of this result{hint}")

    def __contains__(self, name):
        return name == "time" or name in self._index or name in self.parameters

    def unit(self, name):
        """SI unit of a variable ("" when unknown)."""
        info = self.info.get(name)
        return info.unit if info is not None else ""

    def to_pandas(self, names=None):
        """A ``pandas.DataFrame`` indexed by time."""
        import pandas as pd
        names = self.names if names is None else list(names)
        df = pd.DataFrame({n: self[n] for n in names}, index=pd.Index(self.time, name="time"))
        return df

    def to_csv(self, path, names=None):
        """Write ``time`` and the given variables (default: all) as CSV, atomically."""
        names = self.names if names is None else list(names)
        data = np.column_stack([self.time] + [self[n] for n in names])
        header = ",".join(["time"] + names)
        with atomic_path(path, suffix=".csv.part") as tmp, open(tmp, "w") as fh:
            np.savetxt(fh, data, delimiter=",", header=header, comments="", fmt="%.17g")
        return path

    def plot(self, names, ax=None, reference=None, filename=None):
        """Plot variables against time, one subplot per unit; returns the figure.

        Parameters
        ----------
        names : list of str
        reference : dict or Result, optional
            Data to draw dashed for comparison (``reference["time"]`` and names).
        filename : str, optional
            Save the figure there (PNG, SVG, PDF by extension).
        """
        import matplotlib
        if filename is not None and ax is None:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
        names = [names] if isinstance(names, str) else list(names)
        units = []
        for n in names:
            u = self.unit(n)
            if u not in units:
                units.append(u)
        if ax is None:
            fig, axes = plt.subplots(len(units), 1, sharex=True, squeeze=False,
                                     figsize=(7, 2.6 * len(units) + 0.6))
            axes = axes[:, 0]
        else:
            fig, axes = ax.figure, [ax] * len(units)
        for n in names:
            a = axes[units.index(self.unit(n))]
            a.plot(self.time, self[n], label=n)
            if reference is not None and n in reference:
                a.plot(reference["time"], reference[n], "--", label=f"{n} (reference)")
        for a, u in zip(axes, units, strict=True):
            a.set_ylabel(f"[{u}]" if u else "")
            a.grid(True, alpha=0.3)
            a.legend(loc="best", fontsize="small")
        axes[-1].set_xlabel("time [s]")
        fig.tight_layout()
        if filename is not None:
            fig.savefig(filename)
        return fig

    def _repr_html_(self, limit=40):
        """Jupyter view: a table of names, units, final values (first ``limit`` variables)."""
        import html
        rows = "".join(
            f"<tr><td style='text-align:left'><code>{html.escape(n)}</code></td>"
            f"<td>{html.escape(self.unit(n))}</td><td>{self.values[-1, k]:.6g}</td></tr>"
            for k, n in enumerate(self.names[:limit]) if len(self.time))
        more = (f"<tr><td colspan='3'>... {len(self.names) - limit} more</td></tr>"
                if len(self.names) > limit else "")
        return (f"<div><b>{html.escape(repr(self))}</b><table><tr><th>variable</th>"
                f"<th>unit</th><th>final value</th></tr>{rows}{more}</table></div>")

    def __repr__(self):
        return (f"<Result {len(self.names)} variables, {len(self.time)} points, "
                f"t = {self.time[0]:g} .. {self.time[-1]:g}>" if len(self.time) else
                "<Result empty>")
