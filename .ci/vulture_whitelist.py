"""Names vulture (dead-code finder, run by ``.ci/run``) cannot see used: each is read by
something outside Python's static view -- a C struct filled through ctypes, an FMI or
pythonfmu callback, a pytest or Dask hook, a module ``__getattr__`` -- or is a public field
or method of a result object. A name goes here only with the reason it is used.

This file is parsed by vulture, never imported.
"""
_ = object()

# ctypes structures: the attribute assignments fill C structs that the C kernels read
# (fmus/kernel/*.c), which vulture cannot follow
_.counting  # fmus/kernel/pavement.py: _Model
_.n_vehicles  # fmus/kernel/coupled_kernel.py: _CplModel
_.probe_sx
_.probe_dsx
_.probe_sy
_.midpoint  # fmus/kernel/pavement_setup.py: _Params
_.k_road  # fmus/kernel/vehicle.py: VehModel
_.half_h2
_.cq_now
_.cq_prev
_.cv_now
_.cv_prev
_.static_loads
_.iso8608
_.road_k
_.road_phase
_.road_ak
_.road_amp
_.full_mass
_.ops  # tests/test_kernel.py: _Model.ops (the plain products)
_.allocateMemory  # fmi2CallbackFunctions fields (the FMU calls them)
_.freeMemory
_.componentEnvironment
_._keepalive  # holds the ctypes callbacks alive while the FMU may call them

# FMI / pythonfmu callbacks and signatures fixed by the caller
_._fmu_state_to_bytes  # pythonfmu(3) Fmi2Slave/Fmi3Slave serialisation hooks
_._fmu_state_from_bytes
environment  # fmi3 logMessage callback argument (orchestrator/fmi/instance.py)
ta  # cblas dgemm stand-ins in the kernel tests and benchmarks: the C signature's arguments
tb
exc  # __exit__(*exc) of orchestrator/outlock.py
refresh  # tqdm's set_postfix(refresh=) keyword, orchestrator/progress.py
configuration  # **configuration of a build function replaced in tests/faults/test_fmu_cache_faults.py
_.compress_type  # zipfile.ZipInfo attributes set for the archive writers and their fault tests
_._compressor

# module hooks and entry points called by name
__getattr__  # PEP 562 lazy attributes of vrcosim and vrcosim.analysis
__dir__
_non_finite_child  # run as `python -c "...; _non_finite_child()"` by check-fmu (apps/check.py)
_.teardown  # Dask WorkerPlugin hook (apps/sweep/engine.py)
pytestmark  # pytest module marks
libcosim  # a fixture requested for its effect (tests/test_ssp.py: skips without libcosim)

# public fields and methods of result objects (users read them)
_.to_pandas  # vrcosim.api.Result
I2  # fmus/pavement/section.py: Section (second moment of the layers)
vdv_ratio  # orchestrator/analysis/comfort.py: RideComfort
log_growth  # orchestrator/analysis/dynamics.py: LyapunovResult
last_time  # orchestrator/cosim/execution.py: Outcome, the time of the last recorded row
PHASE_ROW  # orchestrator/cosim/fastloop.py: fastloop.c's phase code 0 (a failure while taking the row), read from Chunk.info
