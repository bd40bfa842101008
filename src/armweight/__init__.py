"""armweight — arm weight support for actuated upper-limb rehabilitation exoskeletons.

The package follows the data flow of a weight-support study: recordings in, models and their
identification, control laws, a simulator standing in for the hardware, signals and their
evaluation, tables and reports out, and the study that runs it all.

The native core
---------------
_core     -- the laws, their weight and robot models in C++ (``cpp/``), bound with nanobind;
             the same code behind the C ABI of ``armweight/armweight.h`` for a device's own
             loop (:func:`get_include`, :func:`get_library`)

Recordings in
-------------
io        -- recordings (CSV/Parquet + JSON sidecar), parameter files, atomic writes

Models and identification
-------------------------
models    -- weight models: the sagittal elbow with joint misalignment V(1)–V(12), the robot V(14)
identify  -- hold detection, the V(10)–V(11) fit of a user's weight, the robot's own V(14)
arm       -- J's methods on a multi-DoF URDF robot: Average, Full, Equilibrium, sensitivity

Control
-------
control   -- weight-support laws (transparent, BC, FFTF, FFCM) and learning their feedforward

Simulation, standing in for the hardware
----------------------------------------
sim       -- MuJoCo plants of both devices, virtual participants and the papers' protocols

Signals and evaluation
----------------------
signals   -- EMG and kinematics of the recordings, processed as the two papers do
evaluate  -- tracking errors, effort index, holding torques, workspace areas, statistics

Tables and reports out
----------------------
analysis  -- recordings to the tidy tables behind both papers' figures (``armweight analyze``)
report    -- the papers' figures and one HTML page from those tables (``armweight report``)

Running it
----------
study     -- both papers' experiments on virtual participants, end to end
cli       -- the ``armweight`` command, a thin layer over the above
executor  -- one ``map`` over independent tasks: in this process, local processes or Dask

Errors
------
errors    -- ArmweightError (a ValueError) and its RecordingError and IdentificationError

Equation numbers V(n) refer to Verdel et al. (2021), "A new weight compensation model considering
joint misalignments monitored by a feedforward impedance control method applied to an active
upper-limb exoskeleton"; J(n) to Just et al. (2020), "Human arm weight compensation in
rehabilitation robotics: efficacy of three distinct methods", J. NeuroEng. Rehabil. 17(1),
doi:10.1186/s12984-020-0644-3.
"""

from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from armweight.errors import ArmweightError, IdentificationError, RecordingError

try:
    __version__ = version("armweight")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [
    "ArmweightError",
    "IdentificationError",
    "RecordingError",
    "__version__",
    "get_include",
    "get_library",
]


def _installed(*relatives: str) -> Path:
    # The native files are installed beside the compiled module, which an editable install
    # keeps apart from the sources: look in every folder of the package.
    for relative in relatives:
        for folder in __path__:
            candidate = Path(folder) / relative
            if candidate.exists():
                return candidate
    raise ArmweightError(
        f"armweight's native core is not installed ({relatives[0]} not found): run `uv sync` "
        "(it needs a C++17 compiler)"
    )


def get_include() -> str:
    """The folder to put on a C or C++ compiler's include path for ``armweight/armweight.h``.

    Returns
    -------
    str
        An absolute path, e.g. ``…/site-packages/armweight/include``.

    Examples
    --------
    >>> (Path(get_include()) / "armweight" / "armweight.h").is_file()
    True
    """
    return str(_installed("include/armweight/armweight.h").parent.parent)


_LIBRARIES = {
    # component: the file names, by platform (Linux's SONAME, macOS, Windows)
    "law": ("lib/libarmweight.so.0", "lib/libarmweight.0.dylib", "lib/armweight.dll"),
    "arm": ("lib/libarmweight_arm.so.0", "lib/libarmweight_arm.0.dylib", "lib/armweight_arm.dll"),
}


def get_library(component: str = "law") -> str:
    """A shared library that implements part of the C ABI of ``armweight/armweight.h``.

    Parameters
    ----------
    component : {"law", "arm"}
        ``"law"``: ``libarmweight``, the 1-DoF laws (``aw_law_*``, ``aw_settings_*``,
        ``aw_version``); it needs only the C++ runtime. ``"arm"``: ``libarmweight_arm``, J's
        arm torque and the multi-DoF law (``aw_arm_*``, ``aw_arm_law_*``); it loads Pinocchio's
        libraries from the installed ``pin`` wheel.

    Returns
    -------
    str
        An absolute path, e.g. ``…/site-packages/armweight/lib/libarmweight.so.0`` (the file is
        named by its SONAME; ``.dylib`` on macOS, ``.dll`` on Windows), to link or to load
        (``ctypes.CDLL``).

    Raises
    ------
    ArmweightError
        For an unknown component, or when the native core is not installed.

    Examples
    --------
    >>> "armweight_arm" in Path(get_library("arm")).name
    True
    """
    if component not in _LIBRARIES:
        raise ArmweightError(
            f"unknown native library component {component!r}: use one of {sorted(_LIBRARIES)}"
        )
    return str(_installed(*_LIBRARIES[component]))
