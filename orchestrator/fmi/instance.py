"""FMI 2.0 and 3.0 Co-Simulation instances under fmpy: :class:`FMI2Instance`, :class:`FMI3Instance`.

One instance of an extracted FMU: the binary loaded (a binary that is missing or that this
platform cannot load is an :class:`~vrcosim.fmi.archive.ArchiveError` naming the FMU),
instantiated with logging on and every message kept in :attr:`Instance.log`, initialized
with start values, then stepped, read and written, its state got and set, terminated and
freed once. Every FMI call that returns a status above Warning (or fails in the host: a
NULL instance, a ctypes error) raises ``self.failure(function, status, error)``:
:class:`CallFailed` here, the co-simulation's ``UnitFailed`` in its units
(:mod:`vrcosim.cosim.host`), check-fmu's finding in its instances
(:mod:`vrcosim.apps.check_host`). The fast paths (:meth:`Instance.do_step`, the ports of
:mod:`vrcosim.fmi.ports`) call the raw FMI functions.

An FMU written in Python (pythonfmu, pythonfmu3) runs in this process: its loader puts the
FMU's ``resources`` folder at the front of ``sys.path`` and imports its slave, whose own
imports then come from that folder first -- our FMUs bundle a copy of ``pythonfmu`` there.
Left so, the host's own later imports resolve inside a temporary extraction folder (an
``import pythonfmu.builder`` gets the bundled copy, whose builder finds no binaries and
builds FMUs without them; once the folder is removed, nothing). :func:`host_imports_first`
keeps the host's imports the host's (see there).

FMI 2.0's log: fmpy's native logger proxy (``fmpy.logging.addLoggerProxy``) keeps a single
Python logger per process -- the last one added -- so a logger per instance would hand every
instance's messages to the last one instantiated; the one logger of the process,
:func:`_dispatch_log`, routes each message by the ``componentEnvironment`` token that
:func:`fmi2_callbacks` gives each instance. FMI 3.0's ``logMessage`` is per instance.
"""
from __future__ import annotations

import importlib.machinery
import os
import sys
from contextlib import contextmanager
from ctypes import byref, c_double, c_void_p
from pathlib import Path
from typing import Callable, Iterator, Optional, Sequence

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE, free)
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64
from fmpy.logging import addLoggerProxy

from vrcosim.fmi.archive import ArchiveError
from vrcosim.fmi.ports import Float64Port, RealPort, fmi_function

__all__ = ["Instance", "FMI2Instance", "FMI3Instance", "CallFailed", "STATUS_NAMES",
           "FMI_OK", "FMI_WARNING", "FMI_DISCARD", "FMI_ERROR", "FMI_FATAL", "status_name",
           "load_binary", "fmi2_callbacks", "forget_callbacks", "instance_class",
           "host_imports_first"]

#: the FMI status names by value (fmi2Status and fmi3Status alike)
STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
FMI_OK, FMI_WARNING, FMI_DISCARD, FMI_ERROR, FMI_FATAL = range(5)


def status_name(status: int) -> str:
    """``"Error"`` for 3, ...; the number itself for a status FMI does not define."""
    return STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)


class CallFailed(RuntimeError):
    """An FMI call failed (what :meth:`Instance.failure` raises unless a subclass says
    otherwise). Attributes: ``instance``, ``function``, ``status``, ``messages``."""

    def __init__(self, instance: str, function: str, status: int, messages: list[str]):
        self.instance, self.function, self.status = instance, function, status
        self.messages = messages
        detail = "; ".join(messages[-3:]) if messages else "no message from the FMU"
        super().__init__(f"{instance}: {function} returned {function[:4]}"
                         f"{status_name(status)}: {detail}")


# ------------------------------------------------------------------ FMI 2.0 log
#: log sink of every live FMI 2.0 instance, by the token passed as its componentEnvironment
_LOG_SINKS: dict[int, list] = {}
_LOG_TOKENS = iter(range(1, 1 << 62))


def _dispatch_log(env, instance_name, status, category, message) -> None:
    """The one FMI 2.0 logger of the process: the message to the instance that logged it."""
    sink = _LOG_SINKS.get(int(env or 0))
    if sink is not None:
        sink.append((int(status), message.decode(errors="replace") if message else ""))


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_log)


def fmi2_callbacks(sink: list):
    """``fmi2CallbackFunctions`` whose logger appends ``(status, message)`` to ``sink``;
    :func:`forget_callbacks` (done by :meth:`Instance.release`) ends the routing."""
    token = next(_LOG_TOKENS)
    _LOG_SINKS[token] = sink
    cb = fmi2CallbackFunctions()
    cb.logger = _LOGGER
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    cb.componentEnvironment = c_void_p(token)
    addLoggerProxy(byref(cb))
    cb._token = token
    return cb


def forget_callbacks(cb) -> None:
    """Stop routing the messages of :func:`fmi2_callbacks`' ``cb`` (None: nothing)."""
    _LOG_SINKS.pop(getattr(cb, "_token", 0), None)


def load_binary(kind, path, md, folder: str, name: str):
    """``kind(...)`` (fmpy's ``FMU2Slave`` or ``FMU3Slave``) on the extraction ``folder``;
    a binary that is missing or is not a shared library this platform loads raises
    :class:`~vrcosim.fmi.archive.ArchiveError` naming the FMU ``path`` (fmpy's own error
    would also leave the working directory inside the extraction folder)."""
    cwd = os.getcwd()
    try:
        return kind(guid=md.guid, unzipDirectory=folder,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    except Exception as err:
        text = str(err).replace(str(folder), "<archive>")
        raise ArchiveError(f"{path}: the binary cannot be loaded: {text}") from None
    finally:
        if os.getcwd() != cwd:
            os.chdir(cwd)


def _inside(path: str, root: str, folders: dict[str, str]) -> bool:
    """Whether ``path`` resolves into the (resolved) folder ``root``. ``folders`` memoizes
    the resolved folders of one block's many paths (a path that is not a link resolves to
    its resolved folder plus its name)."""
    folder, name = os.path.split(path)
    if name in ("", ".", "..") or os.path.islink(path):
        return os.path.realpath(path).startswith(root + os.sep)
    if folder not in folders:
        folders[folder] = os.path.realpath(folder)
    return os.path.join(folders[folder], name).startswith(root + os.sep)


@contextmanager
def host_imports_first(folder: str) -> Iterator[None]:
    """While in the block an FMU's code may import from its extraction ``folder``; after
    it, the host's imports are the host's again.

    The ``sys.path`` entries the block added (a Python FMU's ``resources``) move behind
    the host's own (the FMU's modules that the host does not have still import from
    there), and a module the block imported from inside ``folder`` that the host has
    itself -- a bundled copy of a package, e.g. ``pythonfmu`` -- leaves ``sys.modules``
    with its submodules (the FMU keeps the objects it holds; the next import is the
    host's).
    """
    path_before, known = list(sys.path), set(sys.modules)
    try:
        yield
    finally:
        added = [p for p in sys.path if p not in path_before]
        if added:
            sys.path[:] = [p for p in sys.path if p not in added] + added
        root, folders = os.path.realpath(folder), {}
        loaded = [(name, getattr(sys.modules.get(name), "__file__", None))
                  for name in sys.modules.keys() - known]
        inside = {name for name, origin in loaded
                  if origin and isinstance(origin, str) and _inside(origin, root, folders)}
        host_path = [p for p in sys.path if not (p and _inside(p, root, folders))] if inside else []
        for top in {name for name in inside if "." not in name}:
            spec = importlib.machinery.PathFinder.find_spec(top, host_path)
            if spec is None or not spec.origin or _inside(spec.origin, root, folders):
                continue                    # the FMU's own module: it stays
            for name in [n for n in inside if n == top or n.startswith(top + ".")]:
                sys.modules.pop(name, None)


# ------------------------------------------------------------------ instances
class Instance:
    """What :class:`FMI2Instance` and :class:`FMI3Instance` share.

    Parameters
    ----------
    name : str
        Instance name.
    md : fmpy ModelDescription
        The FMU's modelDescription (:func:`vrcosim.fmi.description.model_description`).
    folder : str
        The extracted FMU (:mod:`vrcosim.fmi.archive`); the caller removes it after
        :meth:`release`.
    path : path, optional
        The ``.fmu`` file, as named in a load failure (default ``folder``).
    parameters : dict, optional
        Start values by variable name, set in initialization mode.
    start_time : float
        Start of the experiment, s.

    Attributes
    ----------
    fmu : fmpy FMU2Slave or FMU3Slave
    vr, types : dict
        Value reference and FMI type by variable name.
    log : list of (int, str)
        ``(status, message)`` of every message the FMU logged.
    time : float
        The last communication point stepped from (the start time before), s.
    """

    #: "fmi2" or "fmi3"
    prefix = ""
    #: fmpy's class of the instance
    SLAVE: type = object
    #: FMI type of a variable -> (fmpy's setter, the Python type of its values)
    SETTERS: dict = {}
    #: the port class of :meth:`ref_port`
    PORT: type = RealPort
    #: the FMI function of each operation, as named in a failure
    FUNCTIONS: dict = {}
    # before __init__ sets them (a subclass's check may raise first; release() reads them)
    _alive, _cb, time = False, None, 0.0

    def __init__(self, name: str, md, folder: str, path=None, parameters: Optional[dict] = None,
                 start_time: float = 0.0):
        self.name = name
        self.md = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.log: list[tuple[int, str]] = []
        self.time = start_time
        self._alive = False
        self._cb = None
        self.fmu = load_binary(self.SLAVE, Path(path if path is not None else folder), md,
                               folder, name)
        try:
            with host_imports_first(folder):
                self._instantiate()
            self._alive = True
            self.initialize(start_time, parameters or {})
        except BaseException:
            self.release()      # an instance that fails to start is freed
            raise

    def _instantiate(self) -> None:
        raise NotImplementedError

    def initialize(self, start_time: float, parameters: dict) -> None:
        """Enter initialization mode at ``start_time``, set ``parameters``
        (:meth:`set_parameters`), exit initialization mode."""
        raise NotImplementedError

    @property
    def guid(self) -> str:
        """The FMU's GUID (FMI 2.0) or instantiation token (FMI 3.0)."""
        return self.md.guid

    @property
    def alive(self) -> bool:
        """True between instantiation and :meth:`release`."""
        return self._alive

    def messages(self) -> list[str]:
        """Return the FMU's log messages so far."""
        return [m for _, m in self.log]

    def failure(self, function: str, status: int,
                error: Optional[BaseException] = None) -> Exception:
        """The exception to raise for ``function`` returning ``status`` (``error``: the
        host's own exception, status Fatal); subclasses return their own kind."""
        return CallFailed(self.name, function, status,
                          self.messages() + ([str(error)] if error is not None else []))

    def call(self, function: str, fn: Callable):
        """``fn()``, a call of fmpy's wrappers; fmpy's status exception, or any other (a
        NULL instance, ctypes), raised as :meth:`failure` of ``function``."""
        try:
            return fn()
        except FMICallException as err:
            raise self.failure(function, int(err.status)) from None
        except Exception as err:  # instantiate failing, ctypes errors
            raise self.failure(function, FMI_FATAL, err) from None

    def refs(self, names: Sequence[str]) -> list[int]:
        """Return the value references of ``names``."""
        return [self.vr[n] for n in names]

    def set_parameters(self, values: dict) -> None:
        """Set values by variable name (start values in initialization mode), grouped by
        FMI type, each converted to its type; KeyError for a name the FMU does not have,
        TypeError for a type the host does not set."""
        groups: dict[str, tuple[list, list]] = {}
        for name, value in values.items():
            if name not in self.vr:
                raise KeyError(f"{self.name} has no variable {name!r}")
            kind = self.types[name]
            if kind not in self.SETTERS:
                raise TypeError(f"{self.name}: variable {name!r} has type {kind}, which the "
                                f"host does not set")
            refs, vals = groups.setdefault(kind, ([], []))
            refs.append(self.vr[name])
            vals.append(self.SETTERS[kind][1](value))
        for kind, (refs, vals) in groups.items():
            setter = getattr(self.fmu, self.SETTERS[kind][0])
            self.call(f"{self.prefix}Set{kind}", lambda: setter(refs, vals))

    def get_real(self, refs: Sequence[int]) -> list[float]:
        """The Real (FMI 2.0) or Float64 (FMI 3.0) values of ``refs``, through fmpy."""
        get = self.fmu.getFloat64 if self.prefix == "fmi3" else self.fmu.getReal
        return self.call(self.PORT.GET, lambda: get(list(refs)))

    def set_real(self, refs: Sequence[int], values: Sequence[float]) -> None:
        """Set the Real / Float64 variables ``refs`` to ``values``, through fmpy."""
        set_ = self.fmu.setFloat64 if self.prefix == "fmi3" else self.fmu.setReal
        self.call(self.PORT.SET, lambda: set_(list(refs), [float(v) for v in values]))

    def port(self, names: Sequence[str]):
        """Return a preallocated reader/writer of the Real / Float64 variables ``names``."""
        return self.ref_port(self.refs(names))

    def ref_port(self, refs: Sequence[int], values=None):
        """Return a preallocated reader/writer (:attr:`PORT`) of the variables with
        references ``refs`` (``values``: the ctypes ``c_double`` array it reads into and
        writes from, default its own)."""
        return self.PORT(self, refs, values)

    @property
    def raw_do_step(self):
        """The raw ctypes ``fmiXDoStep`` (the fast loop, :mod:`vrcosim.cosim.fastloop`, calls
        it from C), looked up at each call like every raw function (a wrapper put into fmpy's
        table counts or fakes the calls: tests/test_fmi_path.py)."""
        return fmi_function(self.fmu, self.FUNCTIONS["do_step"])

    def get_state(self):
        """``fmiXGetFMUstate``: a new state handle (free it with :meth:`free_state`)."""
        return self.call(self.FUNCTIONS["get_state"], self.fmu.getFMUState)

    def set_state(self, state) -> None:
        """``fmiXSetFMUstate``."""
        self.call(self.FUNCTIONS["set_state"], lambda: self.fmu.setFMUState(state))

    def free_state(self, state) -> None:
        """``fmiXFreeFMUstate``."""
        self.call(self.FUNCTIONS["free_state"], lambda: self.fmu.freeFMUState(state))

    def serialize_state(self, state) -> bytes:
        """``fmiXSerializeFMUstate``: the state as bytes."""
        return self.call(self.FUNCTIONS["serialize"], lambda: self.fmu.serializeFMUState(state))

    def deserialize_state(self, data: bytes):
        """``fmiXDeSerializeFMUstate``: a new state handle from :meth:`serialize_state`'s bytes."""
        return self.call(self.FUNCTIONS["deserialize"],
                         lambda: self.fmu.deserializeFMUState(data))

    def release(self) -> None:
        """Terminate and free the instance once (errors ignored: it is being given up)."""
        if self._alive:
            for fn in (self.fmu.terminate, self.fmu.freeInstance):
                try:
                    fn()
                except Exception:
                    pass
            self._alive = False
        forget_callbacks(self._cb)


class FMI2Instance(Instance):
    """One FMI 2.0 Co-Simulation instance (fmpy's ``FMU2Slave``); see :class:`Instance`."""

    prefix = "fmi2"
    SLAVE = FMU2Slave
    SETTERS = {"Real": ("setReal", float), "Integer": ("setInteger", int),
               "Boolean": ("setBoolean", bool), "String": ("setString", str)}
    PORT = RealPort
    FUNCTIONS = {"do_step": "fmi2DoStep", "get_state": "fmi2GetFMUstate",
                 "set_state": "fmi2SetFMUstate", "free_state": "fmi2FreeFMUstate",
                 "serialize": "fmi2SerializeFMUstate", "deserialize": "fmi2DeSerializeFMUstate"}

    def _instantiate(self) -> None:
        self._cb = fmi2_callbacks(self.log)
        self.call("fmi2Instantiate",
                  lambda: self.fmu.instantiate(callbacks=self._cb, loggingOn=True))

    def initialize(self, start_time: float, parameters: dict) -> None:
        self.call("fmi2SetupExperiment", lambda: self.fmu.setupExperiment(startTime=start_time))
        self.call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)
        self.set_parameters(parameters)
        self.call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def do_step(self, t: float, h: float) -> None:
        """``fmi2DoStep`` from ``t`` over ``h`` (the raw function); :meth:`failure` above
        fmi2Warning."""
        self.time = t
        status = fmi_function(self.fmu, "fmi2DoStep")(self.fmu.component, c_double(t),
                                                      c_double(h), 1)
        if status > 1:
            raise self.failure("fmi2DoStep", int(status))


class FMI3Instance(Instance):
    """One FMI 3.0 Co-Simulation instance (fmpy's ``FMU3Slave``); see :class:`Instance`.

    ValueError naming the FMU when ``md`` is not an FMI 3.0 Co-Simulation description."""

    prefix = "fmi3"
    SLAVE = FMU3Slave
    SETTERS = {"Float64": ("setFloat64", float), "Int32": ("setInt32", int),
               "Boolean": ("setBoolean", bool), "String": ("setString", str)}
    PORT = Float64Port
    FUNCTIONS = {"do_step": "fmi3DoStep", "get_state": "fmi3GetFMUState",
                 "set_state": "fmi3SetFMUState", "free_state": "fmi3FreeFMUState",
                 "serialize": "fmi3SerializeFMUState", "deserialize": "fmi3DeserializeFMUState"}

    def __init__(self, name: str, md, folder: str, path=None, parameters: Optional[dict] = None,
                 start_time: float = 0.0):
        if not md.fmiVersion.startswith("3.") or md.coSimulation is None:
            raise ValueError(f"fmu_path {path if path is not None else folder} is not an "
                             f"FMI 3.0 co-simulation FMU (fmiVersion {md.fmiVersion!r})")
        # fmi3DoStep's out-arguments, allocated once
        self._event, self._terminate = fmi3Boolean(), fmi3Boolean()
        self._early, self._last = fmi3Boolean(), fmi3Float64()
        self._step_args = (byref(self._event), byref(self._terminate), byref(self._early),
                           byref(self._last))
        super().__init__(name, md, folder, path, parameters, start_time)

    def _instantiate(self) -> None:
        self.call("fmi3InstantiateCoSimulation",
                  lambda: self.fmu.instantiate(loggingOn=True, logMessage=self._logger))

    def _logger(self, environment, status, category, message) -> None:
        self.log.append((int(status), message.decode(errors="replace") if message else ""))

    def initialize(self, start_time: float, parameters: dict) -> None:
        self.call("fmi3EnterInitializationMode",
                  lambda: self.fmu.enterInitializationMode(startTime=start_time))
        self.set_parameters(parameters)
        self.call("fmi3ExitInitializationMode", self.fmu.exitInitializationMode)

    def do_step(self, t: float, h: float) -> None:
        """``fmi3DoStep`` from ``t`` over ``h`` (the raw function); :meth:`failure` above
        fmi3Warning."""
        self.time = t
        status = fmi_function(self.fmu, "fmi3DoStep")(self.fmu.component, c_double(t),
                                                      c_double(h), False, *self._step_args)
        if status > 1:
            raise self.failure("fmi3DoStep", int(status))


def instance_class(md) -> type:
    """:class:`FMI3Instance` for an FMI 3.0 modelDescription, else :class:`FMI2Instance`."""
    return FMI3Instance if md.fmiVersion.startswith("3.") else FMI2Instance
