"""Configuration: load, validate against the JSON schema, fill defaults, list cases.

The schema is ``workflow/schemas/config.schema.yaml``, the same file the
Snakefile validates with ``snakemake.utils.validate``; the wheel carries a copy
as ``sandrepro/config.schema.yaml``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import yaml

from sandrepro.geometry.particles import ParticleSpec


class ConfigError(ValueError):
    """A configuration value that the schema does not allow (one-line message)."""


def schema_path() -> Path:
    """Path of the config JSON schema: the source tree's, else the wheel's copy."""
    in_tree = Path(__file__).resolve().parents[2] / "workflow" / "schemas" / "config.schema.yaml"
    if in_tree.is_file():
        return in_tree
    return Path(str(resources.files("sandrepro").joinpath("config.schema.yaml")))


def load_schema() -> dict:
    with open(schema_path()) as f:
        return yaml.safe_load(f)


def _key_path(path) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "<top level>"


def _allowed(error) -> str:
    v, s = error.validator, error.validator_value
    words = {
        "exclusiveMinimum": f"must be > {s}",
        "minimum": f"must be >= {s}",
        "maximum": f"must be <= {s}",
        "exclusiveMaximum": f"must be < {s}",
        "enum": f"must be one of {s}",
        "type": f"must be of type {s}",
        "pattern": f"must match {s}",
        "minItems": f"needs at least {s} items",
        "maxItems": f"takes at most {s} items",
    }
    if v in words:
        return words[v]
    if v == "required":
        return f"missing required key ({error.message})"
    if v == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        return f"{error.message}; allowed keys: {', '.join(allowed)}"
    if v == "oneOf":
        return "needs exactly one of " + " or ".join("/".join(o.get("required", [])) for o in s)
    return error.message


def format_error(error) -> str:
    """One line naming the key, its value and what is allowed."""
    key = _key_path(error.absolute_path)
    value = error.instance
    if isinstance(value, dict):
        text = "{" + ", ".join(sorted(map(str, value))) + "}"
    else:
        text = repr(value)
    return f"config error: {key} = {text}: {_allowed(error)}"


def _check_semantics(config: dict) -> None:
    for i, case in enumerate(config["cases"]):
        axes = case["particle"].get("axes")
        if axes is not None and axes[0] < axes[1]:
            raise ConfigError(
                f"config error: cases[{i}].particle.axes = {axes!r}: aspect ratio "
                f"{axes[0] / axes[1]:.3g} must be >= 1 (major axis first)"
            )
    names = [case_name(c) for c in config["cases"]]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"config error: cases = {dup!r}: case names must be unique")
    rail = config["rail"]
    if not rail["x_min"] < rail["fine_x_min"] < rail["fine_x_max"] < rail["x_max"]:
        raise ConfigError(
            "config error: rail = {x_min, fine_x_min, fine_x_max, x_max}: "
            "must satisfy x_min < fine_x_min < fine_x_max < x_max"
        )


def validate(config: dict) -> dict:
    """Validate ``config`` and return a copy with the schema's defaults filled in.

    Raises
    ------
    ConfigError
        with a one-line message for the first (most relevant) violation.
    """
    import jsonschema
    from jsonschema.exceptions import best_match
    from snakemake.utils import validate as snakemake_validate

    if not isinstance(config, dict):
        raise ConfigError(f"config error: <top level> = {config!r}: must be a mapping")
    schema = load_schema()
    error = best_match(jsonschema.Draft202012Validator(schema).iter_errors(config))
    if error is not None:
        raise ConfigError(format_error(error))
    filled = copy.deepcopy(config)
    snakemake_validate(filled, str(schema_path()), set_default=True)
    _check_semantics(filled)
    return filled


def load(path: str | Path) -> dict:
    """Read a YAML config file, validate it and fill defaults."""
    path = Path(path)
    try:
        with open(path) as f:
            raw = yaml.safe_load(f)
    except FileNotFoundError:
        raise ConfigError(f"config error: file {str(path)!r} not found") from None
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        where = f" line {line + 1}" if line is not None else ""
        raise ConfigError(f"config error: {path}{where}: not valid YAML") from None
    return validate(raw)


def default_config_path() -> Path:
    return Path(__file__).resolve().parents[2] / "config" / "config.yaml"


def case_name(case: dict) -> str:
    """``<study>_<label>_<operation>``, e.g. ``size_0.71mm_traction``."""
    return f"{case['study']}_{case['label']}_{case['operation']}"


@dataclass(frozen=True)
class Case:
    """One paper case: its particles (specs), operation and study."""

    name: str
    study: str
    label: str
    operation: str
    particles: tuple[ParticleSpec, ...]


def cases(config: dict) -> dict[str, Case]:
    """The configured cases by name, in config order."""
    out = {}
    for c in config["cases"]:
        spec = ParticleSpec.from_config(c["particle"])
        out[case_name(c)] = Case(
            case_name(c), c["study"], c["label"], c["operation"], (spec,) * int(c.get("count", 1))
        )
    return out


def get_case(config: dict, name: str) -> Case:
    """The case called ``name``; ConfigError naming the known cases otherwise."""
    all_cases = cases(config)
    if name not in all_cases:
        raise ConfigError(f"unknown case {name!r}; known cases: {', '.join(all_cases)}")
    return all_cases[name]
