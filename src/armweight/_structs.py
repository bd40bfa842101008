"""Python's dataclasses into the native core's structs, field by field, by name.

The bound structs of :mod:`armweight._core` (``RobotCompensation``, ``SupportModel``,
``Feedforward``, ``LawSettings``, ``ArmLawSettings``) have one attribute per C++ field, of the
C++ name; a dataclass of the same field names fills one with :func:`native_struct`, so that no
struct depends on an order of fields.
"""

from dataclasses import fields

from armweight.errors import ArmweightError

__all__ = ["native_struct"]


def native_struct(parameters, native, *, where=None, **converted):
    """``native`` with every field of the dataclass ``parameters`` set by name.

    Parameters
    ----------
    parameters : dataclass instance
        The values.
    native : armweight._core struct
        A default-constructed bound struct with (at least) the dataclass's field names.
    where : str, optional
        The name that starts a refusal (default the dataclass's class name).
    **converted
        Values that replace a field's own (a tuple the struct takes as a list).

    Returns
    -------
    armweight._core struct
        ``native``, filled.

    Raises
    ------
    ArmweightError
        A value the struct's field cannot take (one line naming the field).
    """
    where = where or type(parameters).__name__
    for f in fields(parameters):
        value = converted.get(f.name, getattr(parameters, f.name))
        try:
            setattr(native, f.name, value)
        except TypeError:
            raise ArmweightError(f"{where}.{f.name} = {value!r}: must be a number") from None
        except ValueError as error:
            raise ArmweightError(str(error)) from None
    return native
