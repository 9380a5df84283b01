"""Raw YAML with the scenario's ``!Tag`` mappings: one reader and one writer.

Scenario files and sweep files mark the class of a swappable part with a
YAML tag (``environment: !FmuEnvironment {...}``). Drake's ``yaml_load_typed``
reads them into the schema; the checks that must see the raw text first (the
scenario's pre-check with dotted paths, the sweep's overrides) read it with
:func:`read_tagged_yaml`, which keeps each tagged mapping as a :class:`Tagged`
and reads numbers as YAML 1.2 and Drake do (``1e5``, ``1.0e5``, ``1e-3``; PyYAML's
YAML 1.1 resolver reads those as strings). :func:`dump_tagged_yaml` writes such
data back, tags included.
"""

import dataclasses
import math
import re
import typing

import numpy as np
import yaml

__all__ = ["Tagged", "NON_MAPPING_KEY", "read_tagged_yaml", "dump_tagged_yaml",
           "schema_fields", "type_name"]

#: Key under which a tag on a scalar or list keeps its value (lenient reading:
#: the scenario's pre-check reports it with its dotted path).
NON_MAPPING_KEY = "__non_mapping__"


class Tagged(dict):
    """A YAML mapping that carried a scenario tag (``!GuidedSpring {...}``)."""

    def __init__(self, tag, mapping=()):
        super().__init__(mapping)
        self.tag = tag

    def __repr__(self):
        return f"!{self.tag} {dict.__repr__(self)}"

    def __eq__(self, other):
        return (isinstance(other, Tagged) and self.tag == other.tag
                and dict.__eq__(self, other))

    __hash__ = None


_FLOAT_1_2 = re.compile(r"""^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?
                        |[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$""", re.X)


class _Loader(yaml.SafeLoader):
    """Tags kept as Tagged; a tag on a non-mapping kept under NON_MAPPING_KEY."""


class _StrictLoader(_Loader):
    """As _Loader, but a tag on a non-mapping is a YAML error."""


def _tagged(loader, suffix, node, *, strict):
    if isinstance(node, yaml.MappingNode):
        return Tagged(suffix, loader.construct_mapping(node, deep=True))
    if isinstance(node, yaml.ScalarNode) and loader.construct_scalar(node) in ("", None):
        return Tagged(suffix, {})
    if strict:
        raise yaml.constructor.ConstructorError(
            None, None, f"tag !{suffix} must mark a mapping", node.start_mark)
    return Tagged(suffix, {NON_MAPPING_KEY: loader.construct_object(node, deep=True)})


_Loader.yaml_implicit_resolvers = {
    key: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:float"]
    for key, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_1_2, list("-+0123456789."))
_Loader.add_multi_constructor("!", lambda l, s, n: _tagged(l, s, n, strict=False))
_StrictLoader.add_multi_constructor("!", lambda l, s, n: _tagged(l, s, n, strict=True))


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(Tagged, lambda d, data: d.represent_mapping(f"!{data.tag}", dict(data)))
_Dumper.add_representer(np.float64, lambda d, v: d.represent_float(float(v)))
_Dumper.add_representer(np.int64, lambda d, v: d.represent_int(int(v)))


def read_tagged_yaml(text, *, strict=False):
    """Parses YAML text keeping ``!Tag`` mappings as :class:`Tagged`.

    ``strict``: a tag on a scalar or list raises a YAML error; otherwise its
    value is kept under :data:`NON_MAPPING_KEY` for the caller to report.
    """
    return yaml.load(text, Loader=_StrictLoader if strict else _Loader)


def dump_tagged_yaml(data, *, flow=True):
    """YAML text of plain data and :class:`Tagged` mappings (one line when ``flow``)."""
    text = yaml.dump(data, Dumper=_Dumper, default_flow_style=flow, sort_keys=False,
                     width=math.inf if flow else 100)
    return text.strip() if flow else text


def schema_fields(schema):
    """Field name -> type of a dataclass or a pydrake serializable config, else None."""
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {f.name: hints[f.name] for f in dataclasses.fields(schema)}
    fields = getattr(schema, "__fields__", None)
    if fields is not None:
        return {f.name: f.type for f in fields}
    return None


def type_name(t):
    """The class name a YAML tag uses for ``t``."""
    return getattr(t, "__name__", str(t))
