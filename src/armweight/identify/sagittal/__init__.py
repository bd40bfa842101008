"""Sagittal identification, V(10)–V(11) (see :mod:`armweight.identify.sagittal._fit`)."""

from armweight.identify.sagittal._fit import (
    POSE_COLUMNS,
    SagittalFit,
    SagittalIdentification,
    fit_sagittal,
    identify_sagittal,
)

__all__ = [
    "POSE_COLUMNS",
    "SagittalFit",
    "SagittalIdentification",
    "fit_sagittal",
    "identify_sagittal",
]
