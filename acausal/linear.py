"""Linear analysis: linearization, poles, zeros, transfer functions, modes, steady state.

Every matrix is exact: casadi differentiates the reduced model's expressions at the
operating point, and the implicit algebraic unknowns ``z`` (``alg(x, z, u) = 0``) are
eliminated exactly by the implicit function theorem:
``A = f_x - f_z alg_z^-1 alg_x`` and likewise for ``B``, ``C``, ``D``.

The operating point is the initialized start of the model by default (its fixed start values
and parameters, with the given input values), a :class:`SteadyState`, or ``at=(result, t)``,
a point of a simulation result. A hybrid model (friction, clutches, stops) is linearized
in its active modes at that point, found as :func:`~acausal.simulate` finds them (the
event iteration at the start; at a result's point, its discrete values there and the
relations consistent with them); :attr:`LinearModel.modes` says which.
"""

import casadi as ca
import numpy as np

from .errors import InitializationError, ModelError, ParameterError
from .reduced import reduced_model

__all__ = ["linearize", "modes", "steady_state", "LinearModel", "Modes", "SteadyState"]

#: Up to this many states the matrices are also kept dense (``lin.A``) and eigenvalues come
#: from a dense solver; above, only :attr:`LinearModel.sparse` (and ``modes(k=...)``).
DENSE_LIMIT = 4000


class _Point:
    """An operating point (t, x, z, u, p, d) of a reduced model; ``modes`` the values of
    its discrete variables there (a hybrid model's active modes)."""

    def __init__(self, rm, t, x, z, u, p, d):
        self.rm, self.t = rm, float(t)
        self.x, self.z, self.u = (np.asarray(a, dtype=float) for a in (x, z, u))
        self.p, self.d = np.asarray(p, dtype=float), np.asarray(d, dtype=float)
        npre = len(rm.pre_sources)
        nc = len(rm.condition_names)
        self.modes = dict(zip(rm.discrete_names, self.d[nc:nc + npre].tolist(), strict=True))

    def args(self):
        return [self.t, self.x, self.z, self.u, self.p, self.d]


def _input_vector(rm, values):
    values = dict(values or {})
    unknown = set(values) - set(rm.input_names)
    if unknown:
        raise ParameterError(f"{sorted(unknown)} are not inputs of {rm.name}; inputs: "
                             f"{', '.join(rm.input_names) or 'none'}")
    try:
        return np.array([float(values.get(n, 0.0)) for n in rm.input_names])
    except (TypeError, ValueError):
        raise ParameterError(f"input values of {rm.name} must be numbers, got "
                             f"{values!r}") from None


def _refuse_hybrid(rm, what, modes_too=True):
    """A model with event handlers (an imported FMU's events) has no expressions to
    differentiate; one with modes only where ``modes_too``."""
    if rm.event_handlers or (modes_too and rm.is_hybrid):
        raise ModelError(
            f"{what}: {rm.name} has events ({', '.join(rm.condition_names[:4]) or 'handlers'}"
            f"); {what} of hybrid models is not implemented"
            f"{' (linearize() takes them in their active modes)' if modes_too else ''}")


def _active_modes(rm, t, x, z, u, p, s, pres=None):
    """``(x, z, d)`` of a hybrid model at ``t`` in its active modes: the relations
    consistent with the equations there and the discrete values; from its initialization
    (``pres`` None: the event iteration at the start, as simulate() does) or, given the
    discrete values ``pres`` at that point of a run, with x and z as they are."""
    from .event_iteration import EventFunctions, EventIteration
    from .hybrid_run import EventHandlers
    functions = EventFunctions(rm, ca.DM(u.reshape(-1, 1)))
    iteration = EventIteration(rm, p, s, lambda t: u, functions, EventHandlers())
    if pres is None:
        return iteration.initialize(t)
    d = iteration.with_(rm.d_start, pres=pres, init=0.0)
    c = iteration.consistent(t, lambda c: (x, z), d)
    return x, z, iteration.with_(d, conditions=c)


def _operating_point(rm, at, input_values, parameters):
    p, s = rm.parameter_vector(parameters)
    if at is None:
        u = _input_vector(rm, input_values)
        if rm.is_hybrid:
            x, z, d = _active_modes(rm, 0.0, None, None, u, p, s)
            return _Point(rm, 0.0, x, z, u, p, d)
        x, z = rm.initial_state(p, s, u, 0.0)
        return _Point(rm, 0.0, x, z, u, p, rm.d_start)
    if isinstance(at, SteadyState):
        same = all(getattr(at.rm, k) == getattr(rm, k) for k in (
            "state_names", "algebraic_names", "input_names", "parameter_names"))
        if not same:
            raise ParameterError(f"the steady state is one of {at.rm.name}, whose states "
                                 f"differ from those of {rm.name}")
        return _Point(rm, *at.point.args())
    try:
        result, t = at
    except (TypeError, ValueError):
        raise ParameterError("at= takes None, a SteadyState or (result, t)") from None
    t = float(t)
    if not result.time[0] <= t <= result.time[-1]:
        raise ParameterError(f"t={t:g} is outside the result [{result.time[0]:g}, "
                             f"{result.time[-1]:g}]")

    def value(name, default=None):
        if name in result:
            return float(np.interp(t, result.time, result[name]))
        if default is None:
            raise ParameterError(f"the result has no {name!r}: not a run of {rm.name}?")
        return default
    u = _input_vector(rm, input_values)
    u = np.array([value(n, u[k]) for k, n in enumerate(rm.input_names)])
    x = np.array([value(n) for n in rm.state_names])
    z = np.array([value(n) for n in rm.algebraic_names])
    if not rm.is_hybrid:
        return _Point(rm, t, x, z, u, p, rm.d_start)
    # Discrete values hold between events: the right limit at t.
    k = max(int(np.searchsorted(result.time, t, side="right")) - 1, 0)
    pres = np.array([float(result[n][k]) for n in rm.discrete_names])
    x, z, d = _active_modes(rm, t, x, z, u, p, s, pres)
    return _Point(rm, t, x, z, u, p, d)


def _output_expressions(rm, outputs):
    """The outputs' expressions and names: top-level outputs by default."""
    if outputs is None:
        return rm.out, list(rm.output_names)
    index = rm.services.name_index
    rows = []
    for name in outputs:
        if name in rm.output_names:
            rows.append(rm.out[rm.output_names.index(name)])
        elif name in index:
            rows.append(rm.vars[index[name]])
        else:
            raise ParameterError(
                f"{name!r} is not an output or variable of {rm.name}; outputs: "
                f"{', '.join(rm.output_names) or 'none'}; variables: "
                f"{', '.join(rm.names[:12])}{' ...' if len(rm.names) > 12 else ''}")
    return (ca.vertcat(*rows) if rows else ca.SX(0, 1)), list(outputs)


def _selected_inputs(rm, inputs):
    if inputs is None:
        return list(range(len(rm.input_names))), list(rm.input_names)
    missing = [n for n in inputs if n not in rm.input_names]
    if missing:
        raise ParameterError(f"{missing} are not inputs of {rm.name}; inputs: "
                             f"{', '.join(rm.input_names) or 'none'}")
    return [rm.input_names.index(n) for n in inputs], list(inputs)


def _sparse(dm):
    from scipy.sparse import csc_matrix
    sp = dm.sparsity()
    return csc_matrix((np.array(dm.nonzeros()), sp.row(), sp.colind()), shape=dm.shape)


def linearize(model, inputs=None, outputs=None, at=None, input_values=None, parameters=None):
    """The linear state-space model ``dx = A dx + B du``, ``dy = C dx + D du`` at an
    operating point.

    Parameters
    ----------
    model : Model or ReducedModel
    inputs : list of str, optional
        Top-level inputs (``RealInput`` names) that are the columns of ``B`` and ``D``
        (default: all).
    outputs : list of str, optional
        Top-level outputs (``RealOutput`` names) or any variable names (``"mass.v"``) that
        are the rows of ``C`` and ``D`` (default: the top-level outputs).
    at : None, SteadyState or (Result, float)
        The operating point: the initialized start (default), a steady state, or a point
        of a simulation result (its states, algebraic unknowns and inputs at that time;
        a hybrid model's discrete values there, the right limit at an event).
    input_values : dict, optional
        Values of the inputs at the operating point (default 0; at a result's point, the
        result's where it has them).
    parameters : dict, optional
        Parameter and fixed start values, as for :func:`~acausal.simulate`.

    Returns
    -------
    LinearModel
    """
    rm = reduced_model(model)
    _refuse_hybrid(rm, "linearize", modes_too=False)
    point = _operating_point(rm, at, input_values, parameters)
    columns, input_names = _selected_inputs(rm, inputs)
    y, output_names = _output_expressions(rm, outputs)
    u = rm.u[columns] if columns else ca.SX(0, 1)
    f = ca.vertcat(rm.ode, y)
    # d ode/dx from the model's Jacobian service (the one the integrators and the FMU use;
    # for an explicit ODE its total derivative), the output rows alongside.
    f_x = (ca.vertcat(rm.services.jacobian.ode_x(), ca.jacobian(y, rm.x)) if not rm.nz
           else ca.jacobian(f, rm.x))
    blocks = [f_x, ca.jacobian(f, u)]
    if rm.nz:
        blocks += [ca.jacobian(f, rm.z), ca.jacobian(rm.alg, rm.x), ca.jacobian(rm.alg, u),
                   ca.jacobian(rm.alg, rm.z)]
    values = ca.Function("linearization", rm.arguments(), blocks)(*point.args())
    fx, fu = (_sparse(v) for v in values[:2])
    if rm.nz:
        from scipy.sparse.linalg import splu
        fz, gx, gu, gz = (_sparse(v) for v in values[2:])
        try:
            lu = splu(gz.tocsc())
        except RuntimeError:
            raise InitializationError(
                f"linearize: the algebraic loops of {rm.name} are singular at the operating "
                f"point ({'; '.join(rm.algebraic_loops[:2])})") from None
        from scipy.sparse import csc_matrix
        fx = fx - fz @ csc_matrix(lu.solve(gx.toarray()))
        fu = fu - fz @ csc_matrix(lu.solve(gu.toarray()))
    nx = rm.nx
    fx, fu = fx.tocsr(), fu.tocsr()
    sparse = (fx[:nx], fu[:nx], fx[nx:], fu[nx:])
    return LinearModel(sparse, list(rm.state_names), input_names, output_names, point)


class LinearModel:
    """A linear state-space model, from :func:`linearize`.

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        The matrices (dense; up to DENSE_LIMIT states).
    sparse : tuple of scipy.sparse matrices
        ``(A, B, C, D)`` as sparse matrices, for any size.
    state_names, input_names, output_names : list of str
    time : float
        Time of the operating point.
    modes : dict of str -> float
        A hybrid model's discrete variables at the operating point, by name (the active
        modes the matrices hold in: ``{"clutch.locked": 1.0, ...}``); empty for a
        continuous model. The linearization is that of the equations in those modes: a
        locked friction element contributes its constraint, a sliding one its sliding
        force's derivatives; a mode change is not differentiable and not part of it.
    """

    def __init__(self, sparse, state_names, input_names, output_names, point):
        self.sparse = sparse
        self.state_names, self.input_names = state_names, input_names
        self.output_names = output_names
        self.time = point.t
        self.modes = point.modes
        self._point = point
        self._dense = None

    def _matrices(self):
        if self._dense is None:
            if self.sparse[0].shape[0] > DENSE_LIMIT:
                raise ModelError(f"{self.sparse[0].shape[0]} states: use lin.sparse or "
                                 "modes(model, k=...) (the dense matrices would be too large)")
            self._dense = tuple(m.toarray() for m in self.sparse)
        return self._dense

    A = property(lambda self: self._matrices()[0], doc="State matrix (dense).")
    B = property(lambda self: self._matrices()[1], doc="Input matrix (dense).")
    C = property(lambda self: self._matrices()[2], doc="Output matrix (dense).")
    D = property(lambda self: self._matrices()[3], doc="Feedthrough matrix (dense).")

    def poles(self):
        """Eigenvalues of ``A`` (complex, sorted by real part then imaginary part)."""
        return np.sort_complex(np.linalg.eigvals(self.A).astype(complex))

    def _pair(self, input, output):
        try:
            j = self.input_names.index(input)
        except ValueError:
            raise ParameterError(f"{input!r} is not an input of the linearization; inputs: "
                                 f"{', '.join(self.input_names) or 'none'}") from None
        try:
            i = self.output_names.index(output)
        except ValueError:
            raise ParameterError(f"{output!r} is not an output of the linearization; "
                                 f"outputs: {', '.join(self.output_names) or 'none'}") from None
        return i, j

    def zeros(self, input, output):
        """Invariant zeros of the transfer from ``input`` to ``output`` (the finite
        generalized eigenvalues of the Rosenbrock system matrix)."""
        from scipy.linalg import eigvals
        i, j = self._pair(input, output)
        n = self.A.shape[0]
        system = np.block([[self.A, self.B[:, [j]]], [self.C[[i]], self.D[[i]][:, [j]]]])
        e = np.zeros_like(system)
        e[:n, :n] = np.eye(n)
        found = eigvals(system, e)
        return np.sort_complex(found[np.isfinite(found)].astype(complex))

    def transfer_function(self, input, output):
        """``(num, den)`` of the transfer function from ``input`` to ``output``:
        polynomial coefficients in s, highest power first (``numpy.polyval``'s order)."""
        import warnings

        from scipy.signal import BadCoefficients, ss2tf
        i, j = self._pair(input, output)
        with warnings.catch_warnings():
            # Leading coefficients at rounding level are trimmed below.
            warnings.simplefilter("ignore", BadCoefficients)
            num, den = ss2tf(self.A, self.B[:, [j]], self.C[[i]], self.D[[i]][:, [j]])
        num = np.trim_zeros(np.where(np.abs(num[0]) > 1e-14 * np.max(np.abs(num[0]),
                                                                    initial=0.0),
                                     num[0], 0.0), "f")
        return (num if num.size else np.zeros(1)), den

    def frequency_response(self, w):
        """The complex response ``C (jw I - A)^-1 B + D`` at the angular frequencies
        ``w`` [rad/s]: array of shape (len(w), outputs, inputs)."""
        from scipy.sparse import identity
        from scipy.sparse.linalg import spsolve
        w = np.atleast_1d(np.asarray(w, dtype=float))
        a, b, c, d = self.sparse
        n = a.shape[0]
        out = np.empty((len(w), c.shape[0], b.shape[1]), dtype=complex)
        dense_b = b.toarray()
        for k, wk in enumerate(w):
            x = spsolve((1j * wk * identity(n, format="csc") - a).tocsc(), dense_b)
            out[k] = c @ np.asarray(x).reshape(n, -1) + d.toarray()
        return out

    def bode(self, w=None, ax=None):
        """Bode plot of every input/output pair: magnitude [dB] and phase [deg] over
        ``w`` [rad/s] (default: two decades around the poles). Returns the two axes."""
        import matplotlib.pyplot as plt
        if w is None:
            scale = np.abs(self.poles())
            scale = scale[scale > 0]
            lo, hi = ((scale.min(), scale.max()) if scale.size else (1.0, 1.0))
            w = np.logspace(np.log10(lo) - 2, np.log10(hi) + 2, 400)
        if ax is None:
            _, ax = plt.subplots(2, 1, sharex=True)
        mag_ax, phase_ax = ax
        h = self.frequency_response(w)
        for i, out in enumerate(self.output_names):
            for j, inp in enumerate(self.input_names):
                mag_ax.semilogx(w, 20 * np.log10(np.abs(h[:, i, j])), label=f"{inp} -> {out}")
                phase_ax.semilogx(w, np.degrees(np.unwrap(np.angle(h[:, i, j]))))
        mag_ax.set_ylabel("magnitude [dB]")
        phase_ax.set_ylabel("phase [deg]")
        phase_ax.set_xlabel("angular frequency [rad/s]")
        mag_ax.legend()
        return mag_ax, phase_ax

    def to_scipy(self):
        """The model as a ``scipy.signal.StateSpace``."""
        from scipy.signal import StateSpace
        return StateSpace(self.A, self.B, self.C, self.D)

    def to_control(self):
        """The model as a python-control ``StateSpace`` (needs the ``control`` package)."""
        try:
            import control
        except ImportError:
            raise ModelError("to_control() needs python-control: pip install control") from None
        return control.ss(self.A, self.B, self.C, self.D, states=self.state_names,
                          inputs=self.input_names, outputs=self.output_names)

    def __repr__(self):
        modes = ", ".join(f"{n}={v:g}" for n, v in list(self.modes.items())[:6])
        more = " ..." if len(self.modes) > 6 else ""
        return (f"<LinearModel: {len(self.state_names)} states, {len(self.input_names)} "
                f"inputs, {len(self.output_names)} outputs at t={self.time:g}"
                f"{f' in modes {modes}{more}' if modes else ''}>")


class Modes:
    """Eigen-analysis of a linearized model, from :func:`modes`.

    One mode per complex-conjugate pair of eigenvalues ``lambda`` (the one with positive
    imaginary part) and one per real eigenvalue, sorted by ``|lambda|``.

    Attributes
    ----------
    eigenvalues : numpy.ndarray
        ``lambda`` of each mode.
    frequencies : numpy.ndarray
        Undamped natural frequencies ``|lambda|`` [rad/s].
    frequencies_hz : numpy.ndarray
        The same in Hz.
    damping_ratios : numpy.ndarray
        ``-Re(lambda) / |lambda|`` (1 for a decaying real mode; NaN at ``lambda = 0``).
    shapes : dict of str -> numpy.ndarray
        For each state name, its component in every mode's eigenvector (complex,
        each eigenvector scaled to its largest component 1).
    """

    def __init__(self, eigenvalues, vectors, state_names):
        keep = eigenvalues.imag >= -1e-12 * np.maximum(np.abs(eigenvalues), 1e-300)
        pairs = np.abs(eigenvalues.imag) > 1e-9 * np.maximum(np.abs(eigenvalues), 1e-300)
        keep &= ~(pairs & (eigenvalues.imag < 0))
        lam, vec = eigenvalues[keep], vectors[:, keep]
        order = np.argsort(np.abs(lam), kind="stable")
        self.eigenvalues, vec = lam[order], vec[:, order]
        self.frequencies = np.abs(self.eigenvalues)
        self.frequencies_hz = self.frequencies / (2 * np.pi)
        with np.errstate(divide="ignore", invalid="ignore"):
            self.damping_ratios = np.where(self.frequencies > 0,
                                           -self.eigenvalues.real / self.frequencies, np.nan)
        if vec.size:
            peak = vec[np.argmax(np.abs(vec), axis=0), np.arange(vec.shape[1])]
            vec = vec / np.where(peak == 0, 1.0, peak)
        self.shapes = {name: vec[k] for k, name in enumerate(state_names)}

    def __len__(self):
        return len(self.eigenvalues)

    def __repr__(self):
        shown = ", ".join(f"{f:.4g}" for f in self.frequencies[:6])
        return f"<Modes: {len(self)} modes, frequencies [rad/s] {shown}{' ...' * (len(self) > 6)}>"


def modes(model, k=None, at=None, input_values=None, parameters=None):
    """Natural frequencies, damping ratios and mode shapes of the linearized model.

    Parameters
    ----------
    model : Model or ReducedModel
    k : int, optional
        Only the ``k`` modes of lowest frequency, by the shift-invert sparse eigensolver
        (``scipy.sparse.linalg.eigs``, no dense matrix); default all, dense.
    at, input_values, parameters
        The operating point, as for :func:`linearize`.

    Returns
    -------
    Modes
    """
    lin = linearize(model, inputs=[], outputs=[], at=at, input_values=input_values,
                    parameters=parameters)
    a = lin.sparse[0]
    if k is None:
        lam, vec = np.linalg.eig(lin.A)
        return Modes(lam.astype(complex), vec.astype(complex), lin.state_names)
    from scipy.sparse.linalg import ArpackNoConvergence, eigs
    k = int(k)
    n = a.shape[0]
    if not 0 < 2 * k < n - 1:
        raise ParameterError(f"k={k}: give 0 < 2k < {n - 1} (the model has {n} states), or "
                             "k=None for all modes")
    # Eigenvalues come in pairs: 2k of them nearest to a shift just off 0 (0 itself is an
    # eigenvalue of models with rigid-body modes).
    scale = float(abs(a).max()) or 1.0
    try:
        lam, vec = eigs(a.tocsc(), k=2 * k, sigma=-1e-8 * scale, which="LM")
    except ArpackNoConvergence as exc:
        raise ModelError(f"modes: the sparse eigensolver did not converge ({exc})") from None
    found = Modes(lam, vec, lin.state_names)
    keep = slice(0, k)
    found.eigenvalues, found.frequencies = found.eigenvalues[keep], found.frequencies[keep]
    found.frequencies_hz = found.frequencies_hz[keep]
    found.damping_ratios = found.damping_ratios[keep]
    found.shapes = {n: v[keep] for n, v in found.shapes.items()}
    return found


class SteadyState:
    """An equilibrium of a model, from :func:`steady_state`: ``ss["mass.s"]`` is a
    variable's value there; ``ss.states`` the states by name."""

    def __init__(self, point):
        self.point, self.rm = point, point.rm
        rm = point.rm
        values = np.array(ca.Function("vars", rm.arguments(), [rm.vars])(*point.args()))
        self._values = dict(zip(rm.names, values.ravel(), strict=True))
        self._values.update(zip(rm.parameter_names, point.p, strict=True))
        self.states = dict(zip(rm.state_names, point.x, strict=True))
        self.inputs = dict(zip(rm.input_names, point.u, strict=True))

    def __getitem__(self, name):
        try:
            return float(self._values[name])
        except KeyError:
            raise KeyError(f"{name!r} is not a variable of {self.rm.name}") from None

    def __contains__(self, name):
        return name in self._values

    def __repr__(self):
        shown = ", ".join(f"{n}={v:.6g}" for n, v in list(self.states.items())[:6])
        return f"<SteadyState of {self.rm.name}: {shown}>"


def steady_state(model, inputs=None, parameters=None, pin=None, tol=1e-12, max_iter=50):
    """An equilibrium ``der(x) = 0`` of the model equations, by Newton's method from the
    start values.

    Parameters
    ----------
    model : Model or ReducedModel
    inputs : dict, optional
        Constant values of the top-level inputs (default 0).
    parameters : dict, optional
        Parameter values, as for :func:`~acausal.simulate`.
    pin : dict, optional
        Values of states that the equilibrium does not determine (the position of a free
        mass: a rigid-body mode); without them such a model raises an error naming them.
    tol : float
        Tolerance on the residual, relative to the size of the unknowns.

    Returns
    -------
    SteadyState
    """
    rm = reduced_model(model)
    _refuse_hybrid(rm, "steady_state")
    pin = dict(pin or {})
    unknown = [n for n in pin if n not in rm.state_names]
    if unknown:
        raise ParameterError(f"pin: {unknown} are not states of {rm.name}; states: "
                             f"{', '.join(rm.state_names)}")
    p, s = rm.parameter_vector(parameters)
    u = _input_vector(rm, inputs)
    rows = [rm.state_names.index(n) for n in pin]
    w = ca.vertcat(rm.x, rm.z)
    residual = ca.vertcat(rm.ode, rm.alg, rm.x[rows] - ca.DM([pin[n] for n in pin])
                          if rows else ca.SX(0, 1))
    if w.numel() > DENSE_LIMIT:
        raise ModelError(f"steady_state: {w.numel()} unknowns; the dense Newton here takes "
                         f"at most {DENSE_LIMIT}")
    fun = ca.Function("steady", [w, rm.t, rm.u, rm.p, rm.d],
                      [residual, ca.densify(ca.jacobian(residual, w))])
    x, z = _start_guess(rm, p, s, u)
    y = np.concatenate([x, z])
    for _ in range(max_iter):
        r, jac = (np.array(a) for a in fun(y, 0.0, u, p, rm.d_start))
        r = r.ravel()
        if np.max(np.abs(r), initial=0.0) <= tol * (1 + np.max(np.abs(y), initial=0.0)):
            break
        # Least squares: consistent also with pins added to a singular system.
        step = np.linalg.lstsq(jac, -r, rcond=None)[0]
        y = y + step
    else:
        raise InitializationError(f"steady_state: Newton did not converge for {rm.name} "
                                  f"(largest residual {np.max(np.abs(r)):.3g})")
    free = _undetermined(jac, rm)
    if free:
        raise InitializationError(
            f"steady_state: {rm.name} has no unique equilibrium: {', '.join(free)} "
            "are not determined (a rigid-body mode: a free mass or shaft); give their "
            "values with pin={...}")
    nx = rm.nx
    return SteadyState(_Point(rm, 0.0, y[:nx], y[nx:], u, p, rm.d_start))


def _start_guess(rm, p, s, u):
    """The initialized start if it exists, else the guesses (an equilibrium need not be
    consistent with the fixed start values)."""
    try:
        return rm.initial_state(p, s, u, 0.0)
    except InitializationError:
        return np.array(rm.x_guess, dtype=float), np.array(rm.z_guess, dtype=float)


def _undetermined(jac, rm):
    """States in the null space of the steady-state Jacobian (with the pins' rows)."""
    n = jac.shape[1]
    if n == 0:
        return []
    sv, vt = np.linalg.svd(jac)[1:]
    rank = int(np.sum(sv > 1e-10 * max(sv.max(initial=0.0), 1e-300)))
    null = vt[rank:]
    if not null.size:
        return []
    weight = np.max(np.abs(null[:, :rm.nx]), axis=0)
    return [rm.state_names[k] for k in np.flatnonzero(weight > 1e-8)]
