"""One way from a parameters NamedTuple to the numba structref a compiled kernel takes.

A kernel that reads many parameters takes them as one structref (one pointer to unbox per call,
where a NamedTuple's fields are unboxed one by one): :class:`StructRefOf` is the base of such a
structref's numba type (its fields' types without literal values) and :func:`define` builds the
type from the NamedTuple's annotations and gives it its Python proxy. Each user keeps its own
``pack`` kernel (``structref.new`` and one assignment per field): numba caches it on disk, where
a constructor generated from the field names (``structref.define_proxy``) would be compiled again
in every process. Used by ``resolvers._step`` (``StepParams`` -> ``StepData``) and
``control._pair_kernels`` (``PairsParams`` -> ``PairsData``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, get_type_hints

from numba import types
from numba.experimental import structref


class StructRefOf(types.StructRef):
    """The base of a NamedTuple's structref type: the fields typed as the NamedTuple declares them."""

    def preprocess_fields(self, fields):
        """numba's hook: the fields' types without literal values."""
        return tuple((name, types.unliteral(t)) for name, t in fields)


def define(
    params: type,
    type_class: type[StructRefOf],
    proxy_class: type[structref.StructRefProxy],
    field_type: Callable[[str, Any], Any],
) -> StructRefOf:
    """The numba type (an instance of ``type_class``) of the structref holding ``params``' fields.

    Args:
        params: the NamedTuple class; its annotations, in order, are the structref's fields.
        type_class: the ``@structref.register``-ed subclass of :class:`StructRefOf` (module-level,
            so that numba's cache can name it).
        proxy_class: the ``StructRefProxy`` subclass Python sees; boxing is defined for it here.
        field_type: ``(name, annotation) -> numba type`` of each field.
    """
    t = type_class([(name, field_type(name, ann)) for name, ann in get_type_hints(params).items()])
    structref.define_boxing(type_class, proxy_class)
    return t
