"""A checked FMU on disk and running instances of it (the FMI-mirroring layer, on fmpy).

:func:`open_fmu` extracts an FMU with :func:`~acausal.fmi.safety.safe_extract` into a private
temporary folder, reads its model description with
:func:`~acausal.fmi.safety.read_model_description` and checks that a binary for this platform
exists. :class:`Instance` is one instantiated FMU (FMI 2.0 or 3.0, Model Exchange or
Co-Simulation) with snake_case methods; every failing FMI call raises
:class:`~acausal.FMUError` with the function, the status and the FMU's own log lines.
"""

import os
import shutil
import tempfile
import weakref
from dataclasses import dataclass

import numpy as np

from ..errors import FMUError
from .build import platform_dirs
from .safety import read_model_description, safe_extract

__all__ = ["OpenFMU", "open_fmu", "Instance", "EventInfo"]

_KNOWN_PLATFORMS = ("linux64", "linux32", "win64", "win32", "darwin64", "x86_64-linux",
                    "aarch64-linux", "x86-linux", "x86_64-windows", "x86-windows",
                    "x86_64-darwin", "aarch64-darwin")
_LOG_LINES = 20
#: Event iterations (newDiscreteStates / updateDiscreteStates calls) at one instant before
#: the FMU is reported as not converging.
MAX_DISCRETE_ITERATIONS = 100


@dataclass(frozen=True)
class EventInfo:
    """The outcome of an FMU's event iteration (FMI 2.0 ``fmi2EventInfo``, the outputs of
    FMI 3.0 ``fmi3UpdateDiscreteStates``).

    Attributes
    ----------
    terminate : bool
        The FMU asks to end the simulation (``terminateSimulation``).
    states_changed : bool
        The FMU changed its continuous states (``valuesOfContinuousStatesChanged``).
    next_event_time : float or None
        The FMU's next time event (``nextEventTime`` when ``nextEventTimeDefined``).
    """

    terminate: bool
    states_changed: bool
    next_event_time: float = None


class OpenFMU:
    """An extracted, checked FMU.

    Attributes
    ----------
    path : str
        The ``.fmu`` file.
    directory : str
        Private extraction folder (removed by :meth:`close` or when garbage collected).
    description : ModelDescription
    """

    def __init__(self, path):
        self.path = os.fspath(path)
        self.directory = tempfile.mkdtemp(prefix="acausal_fmu_import_")
        self._cleanup = weakref.finalize(self, shutil.rmtree, self.directory, True)
        try:
            safe_extract(self.path, self.directory)
            self.description = read_model_description(self.directory, self.path)
        except BaseException:
            self.close()
            raise

    @property
    def name(self):
        return self.description.model_name

    def library(self, kind):
        """Path of the shared library of interface ``kind`` (``"me"`` or ``"cs"``)."""
        md = self.description
        iface = md.model_exchange if kind == "me" else md.co_simulation
        if iface is None:
            other = "Co-Simulation" if kind == "me" else "Model Exchange"
            raise FMUError(f"{self.path}: the FMU provides no "
                           f"{'Model Exchange' if kind == 'me' else 'Co-Simulation'} "
                           f"interface (only {other})")
        fmi2_dir, fmi3_dir, suffix = platform_dirs()
        platform = fmi2_dir if md.fmi_version == "2.0" else fmi3_dir
        binaries = os.path.join(self.directory, "binaries")
        library = os.path.join(binaries, platform, iface["model_identifier"] + suffix)
        if os.path.isfile(library):
            return library
        present = sorted(d for d in os.listdir(binaries)) if os.path.isdir(binaries) else []
        if os.path.isdir(os.path.join(binaries, platform)):
            raise FMUError(f"{self.path}: binary binaries/{platform}/"
                           f"{iface['model_identifier']}{suffix} is missing")
        if present:
            raise FMUError(f"{self.path}: the FMU has binaries for {', '.join(present)} only, "
                           f"not for this platform ({platform})")
        raise FMUError(f"{self.path}: the FMU contains no binaries (binaries/{platform}/"
                       f"{iface['model_identifier']}{suffix} is missing)")

    def close(self):
        """Remove the extraction folder."""
        self._cleanup()

    def __repr__(self):
        return f"<OpenFMU {self.path}: {self.name}, FMI {self.description.fmi_version}>"


def open_fmu(path):
    """Extract and check an FMU; see :class:`OpenFMU`."""
    if isinstance(path, OpenFMU):
        return path
    return OpenFMU(path)


# FMI 2.0 loggers are variadic, which ctypes cannot receive; fmpy's native proxy formats the
# message and forwards it to one process-wide Python logger. That logger must outlive every
# instance (a freed callback would crash the next FMU that logs through fmpy's default
# callbacks), so there is one dispatcher, routing by the componentEnvironment pointer.
_FMI2_LOGGER = None
_BY_ENVIRONMENT = weakref.WeakValueDictionary()


def _dispatch(environment, instance_name, status, category, message):
    target = _BY_ENVIRONMENT.get(environment or 0)
    if target is not None:
        target._logger(None, instance_name, status, category, message)
        return
    # Not ours (e.g. fmpy.simulate_fmu with its default callbacks): print as fmpy does.
    label = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"][status] \
        if 0 <= status < 6 else str(status)
    text = message.decode("utf-8", "replace") if isinstance(message, bytes) else message
    print(f"[{label}] {text}")


def _fmi2_callbacks(instance, fmpy):
    from ctypes import byref, c_void_p

    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )
    global _FMI2_LOGGER
    if _FMI2_LOGGER is None:
        _FMI2_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _FMI2_LOGGER
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    key = id(instance)
    callbacks.componentEnvironment = c_void_p(key)
    _BY_ENVIRONMENT[key] = instance
    try:
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(byref(callbacks))
    except Exception:   # no proxy for this platform: messages arrive unformatted
        pass
    return callbacks


class _HeldInputs:
    """Inputs for fmpy's CVode solver: set by the caller between steps, nothing to apply."""

    @staticmethod
    def apply(time, continuous=True, discrete=False, after_event=False):
        return None


class Instance:
    """One running FMU instance.

    Parameters
    ----------
    fmu : OpenFMU
    kind : {"me", "cs"}
    name : str
        Instance name.
    """

    def __init__(self, fmu, kind, name):
        import fmpy.fmi2
        import fmpy.fmi3

        self.fmu, self.kind, self.name = fmu, kind, name
        md = fmu.description
        self.v2 = md.fmi_version == "2.0"
        library = fmu.library(kind)
        iface = md.model_exchange if kind == "me" else md.co_simulation
        self.log = []
        classes = {("me", True): fmpy.fmi2.FMU2Model, ("cs", True): fmpy.fmi2.FMU2Slave,
                   ("me", False): fmpy.fmi3.FMU3Model, ("cs", False): fmpy.fmi3.FMU3Slave}
        cwd = os.getcwd()
        try:
            self._fmu = classes[kind, self.v2](
                guid=md.guid, modelIdentifier=iface["model_identifier"],
                unzipDirectory=fmu.directory, instanceName=name, libraryPath=library)
        except Exception as exc:
            raise FMUError(f"{fmu.path}: cannot load the binary "
                           f"{os.path.relpath(library, fmu.directory)}: {exc}") from None
        finally:
            # fmpy changes into the binary's folder to load it and stays there on failure.
            os.chdir(cwd)
        self._instantiate(fmpy)
        self.nx = len(md.derivatives)

    def _logger(self, *args):
        # FMI 2.0: (component, instanceName, status, category, message); FMI 3.0:
        # (instanceEnvironment, status, category, message).
        status, message = (args[2], args[4]) if self.v2 else (args[1], args[3])
        label = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal"}.get(status, "?")
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else message
        self.log.append(f"[{label}] {text}")
        del self.log[:-_LOG_LINES]

    def _instantiate(self, fmpy):
        if self.v2:
            self._callbacks = _fmi2_callbacks(self, fmpy)
            self._call("instantiate", callbacks=self._callbacks, loggingOn=True)
        else:
            self._call("instantiate", loggingOn=True, logMessage=self._logger)

    def _call(self, function, *args, **kwargs):
        try:
            return getattr(self._fmu, function)(*args, **kwargs)
        except Exception as exc:
            lines = "\n".join("  " + line for line in self.log[-8:])
            detail = f"; the FMU logged:\n{lines}" if lines else ""
            raise FMUError(f"{self.fmu.path} (instance {self.name}): {function} failed: "
                           f"{exc}{detail}") from None

    # -- FMI calls ------------------------------------------------------------------------
    def setup(self, start_time, stop_time=None, tolerance=None):
        """Set up the experiment and enter initialization mode."""
        if self.v2:
            self._call("setupExperiment", tolerance=tolerance, startTime=start_time,
                       stopTime=stop_time)
            self._call("enterInitializationMode")
        else:
            self._call("enterInitializationMode", tolerance=tolerance, startTime=start_time,
                       stopTime=stop_time)

    def exit_initialization(self):
        """Leave initialization mode; Model Exchange: run the initial event iteration (the
        FMU is in event mode after ``exitInitializationMode``) and enter continuous-time
        mode.

        Returns
        -------
        EventInfo or None
            What the initial event iteration reported (None for Co-Simulation).
        """
        self._call("exitInitializationMode")
        if self.kind != "me":
            return None
        info = self.update_discrete_states()
        self._call("enterContinuousTimeMode")
        return info

    def enter_event_mode(self):
        self._call("enterEventMode")

    def enter_continuous_time_mode(self):
        self._call("enterContinuousTimeMode")

    def update_discrete_states(self):
        """The event iteration in event mode: ``fmi2NewDiscreteStates`` /
        ``fmi3UpdateDiscreteStates`` until the FMU needs no further iteration (or asks to
        terminate).

        Returns
        -------
        EventInfo
            Flags and next time event accumulated over the iterations.
        """
        changed = False
        for _ in range(MAX_DISCRETE_ITERATIONS):
            (needed, terminate, _, values_changed, time_defined,
             next_time) = self._call("newDiscreteStates" if self.v2 else "updateDiscreteStates")
            changed = changed or bool(values_changed)
            if terminate or not needed:
                return EventInfo(bool(terminate), changed,
                                 float(next_time) if time_defined else None)
        raise FMUError(f"{self.fmu.path} (instance {self.name}): the event iteration did not "
                       f"converge (discrete states still changing after "
                       f"{MAX_DISCRETE_ITERATIONS} iterations)")

    def get_real(self, refs):
        if not len(refs):
            return np.zeros(0)
        return np.array(self._call("getReal" if self.v2 else "getFloat64", list(refs)),
                        dtype=float)

    def set_real(self, refs, values):
        if len(refs):
            self._call("setReal" if self.v2 else "setFloat64", list(refs),
                       [float(v) for v in values])

    def do_step(self, t, h):
        """One communication step; False when the FMU discarded it."""
        try:
            self._fmu.doStep(t, h)
        except Exception as exc:
            if "discard" in str(exc):
                return False
            self._call("doStep", t, h)   # re-raise with the log lines
        return True

    def get_state(self):
        return self._call("getFMUstate" if self.v2 else "getFMUState")

    def set_state(self, state):
        self._call("setFMUstate" if self.v2 else "setFMUState", state)

    def free_state(self, state):
        self._call("freeFMUstate" if self.v2 else "freeFMUState", state)

    def set_time(self, t):
        self._call("setTime", t)

    def set_states(self, x):
        from ctypes import c_double
        buf = (c_double * self.nx)(*x)
        self._call("setContinuousStates", buf, self.nx)

    def get_states(self):
        from ctypes import c_double
        buf = (c_double * self.nx)()
        self._call("getContinuousStates", buf, self.nx)
        return np.array(buf[:], dtype=float)

    def get_derivatives(self):
        from ctypes import c_double
        buf = (c_double * self.nx)()
        self._call("getDerivatives" if self.v2 else "getContinuousStateDerivatives", buf,
                   self.nx)
        return np.array(buf[:], dtype=float)

    def directional_derivative(self, unknowns, knowns, seed):
        """d(unknowns)/d(knowns) times ``seed`` (value references; same call in 2.0 and 3.0)."""
        return np.array(self._call("getDirectionalDerivative", list(unknowns), list(knowns),
                                   list(seed)), dtype=float)

    def set_parameters(self, refs, values):
        """Change tunable parameters during the run: FMI 2.0 and 3.0 Model Exchange allow
        that in event mode only."""
        self._call("enterEventMode")
        self.set_real(refs, values)
        self.update_discrete_states()
        self._call("enterContinuousTimeMode")

    def completed_integrator_step(self):
        """Tell the FMU that the integrator accepted a step at the current point.

        Returns
        -------
        (bool, bool)
            Whether the FMU requests event mode (a step event) and whether it asks to
            terminate the simulation.
        """
        enter, terminate = self._call("completedIntegratorStep")
        return bool(enter), bool(terminate)

    def cvode(self, n_indicators, start_time, rtol, max_step):
        """fmpy's CVode solver for this Model Exchange instance (states, derivatives, event
        indicators and nominals through the FMU's own functions; roots of the indicators
        located by CVode, as in ``fmpy.simulate_fmu``). Inputs are held: set them before
        :meth:`CVodeSolver.step`."""
        from fmpy.sundials import CVodeSolver
        f = self._fmu
        return CVodeSolver(
            nx=self.nx, nz=n_indicators, get_x=f.getContinuousStates,
            set_x=f.setContinuousStates,
            get_dx=f.getDerivatives if self.v2 else f.getContinuousStateDerivatives,
            get_z=f.getEventIndicators, get_nominals=f.getNominalsOfContinuousStates,
            set_time=f.setTime, input=_HeldInputs(), startTime=start_time,
            maxStep=max_step, relativeTolerance=rtol)

    def get_event_indicators(self, n):
        from ctypes import c_double
        buf = (c_double * n)()
        self._call("getEventIndicators", buf, n)
        return np.array(buf[:], dtype=float)

    def reset(self):
        """Back to the state after instantiation (all variables at their start values)."""
        self._call("reset")

    def close(self):
        """Terminate and free the instance (errors while terminating are ignored: the
        instance is going away)."""
        if self._fmu is None:
            return
        try:
            self._fmu.terminate()
        except Exception:
            pass
        try:
            self._fmu.freeInstance()
        except Exception:
            pass
        self._fmu = None
