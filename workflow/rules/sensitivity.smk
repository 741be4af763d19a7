# Sensitivity: one configured case rerun with open choices of the model changed (config
# `sensitivity`); the report compares each variant's peak mu with the base run's.
# Included after analysis.smk (RUN_FILE) and simulate.smk (results/config.yaml, numba warm-up).

import copy as _copy
import json as _json
import shlex as _shlex

from sandrepro.config import apply_overrides as _apply_overrides

_SENSITIVITY = config["sensitivity"]
#: The case rerun (a configured case name), or None: no sensitivity runs.
SENSITIVITY_CASE = _SENSITIVITY["case"]
#: Variant name -> {dotted config key: value}; a variant set to null is off (so that a profile
#: merged over config.yaml, such as config/quick.yaml, can drop one).
SENSITIVITY_VARIANTS = {
    name: dict(overrides)
    for name, overrides in _SENSITIVITY["variants"].items()
    if overrides
} if SENSITIVITY_CASE else {}


def _set_items(overrides):
    """``key=value`` items for ``sandrepro run --set`` (values as JSON, which YAML reads)."""
    return [f"{key}={_json.dumps(value)}" for key, value in overrides.items()]


if SENSITIVITY_VARIANTS:
    if SENSITIVITY_CASE not in CASES:
        sys.exit(f"config error: sensitivity.case = {SENSITIVITY_CASE!r}: not a configured "
                 f"case (one of {', '.join(CASES)})")
    for _name, _overrides in SENSITIVITY_VARIANTS.items():
        try:
            _apply_overrides(_copy.deepcopy(dict(config)), _set_items(_overrides))
        except sandrepro_config.ConfigError as _exc:
            sys.exit(f"config error: sensitivity.variants.{_name}: {_exc}")


def sensitivity_runs():
    """Run files of the sensitivity variants (config order)."""
    return expand("results/sensitivity/{variant}.nc", variant=list(SENSITIVITY_VARIANTS))


def sensitivity_base():
    """The base run the variants are compared with (none when there are no variants)."""
    return [RUN_FILE.format(case=SENSITIVITY_CASE)] if SENSITIVITY_VARIANTS else []


def sensitivity_params():
    """What the report needs to label the variants."""
    return {"case": SENSITIVITY_CASE, "variants": SENSITIVITY_VARIANTS}


def sensitivity_targets():
    return sensitivity_runs()


# The run remeshes the case from the variant's config (no --mesh): a variant may change the
# particle mesh; the case mesh is an input only so that meshing errors show up first.
rule sensitivity_run:
    input:
        config="results/config.yaml",
        mesh=lambda wc: f"results/meshes/cases/{SENSITIVITY_CASE}.vtu",
        warm="results/.numba_warm",
    output:
        run="results/sensitivity/{variant}.nc",
    params:
        case=SENSITIVITY_CASE,
        overrides=lambda wc: SENSITIVITY_VARIANTS[wc.variant],
        sets=lambda wc: " ".join(
            f"--set {_shlex.quote(item)}" for item in _set_items(SENSITIVITY_VARIANTS[wc.variant])
        ),
    wildcard_constraints:
        variant="|".join(SENSITIVITY_VARIANTS) or "NONE",
    threads: 1
    resources:
        runtime=480,
    log:
        "logs/sensitivity/{variant}.log",
    message:
        "Rerunning case {params.case} for the sensitivity variant {wildcards.variant}: "
        "{params.sets}"
    shell:
        "NUMBA_NUM_THREADS={threads} sandrepro --config {input.config} run {params.case} "
        "{params.sets} --no-progress --json -o {output.run} > {log} 2>&1"


rule sensitivity:
    input:
        sensitivity_runs(),
