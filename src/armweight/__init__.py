"""armweight — arm weight support for actuated upper-limb rehabilitation exoskeletons.

The package follows the data flow of a weight-support study:

``io``
    Recordings (CSV/Parquet + JSON sidecar), parameter files, atomic writes.
``models``
    Weight models: the sagittal model with joint misalignment, V(1)–V(12).
``identify``
    Static plateau detection and the V(10) fit of a user's weight parameters.
``sim``
    Stand-ins for hardware; for now a model-based synthetic calibration.
``cli``
    The ``armweight`` command, a thin layer over the above.

Equation numbers V(n) refer to Verdel et al. (2021), "A new weight compensation model considering
joint misalignments monitored by a feedforward impedance control method applied to an active
upper-limb exoskeleton"; J(n) to Just et al. (2020), "Human arm weight compensation in
rehabilitation robotics: efficacy of three distinct methods", J. NeuroEng. Rehabil. 17(1),
doi:10.1186/s12984-020-0644-3.
"""

from importlib.metadata import PackageNotFoundError, version

from armweight.errors import ArmweightError, IdentificationError, RecordingError

try:
    __version__ = version("armweight")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["ArmweightError", "IdentificationError", "RecordingError", "__version__"]
