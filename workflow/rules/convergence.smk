# Convergence study: configured cases rerun with numerical choices of the model changed (config
# `convergence`); the report compares each variant's peak mu, post-fracture mean mu and final
# fragment count with the base run's. Target: `snakemake --cores 2 convergence`.
# Included after analysis.smk (RUN_FILE) and simulate.smk (results/config.yaml, numba warm-up).

import copy as _copy
import json as _json
import shlex as _shlex

from sandrepro.config import apply_overrides as _apply_overrides

_CONVERGENCE = config["convergence"]
#: The cases rerun (configured case names, config order).
CONVERGENCE_CASES = list(_CONVERGENCE["cases"])
#: Variant name -> {dotted config key: value}; a variant set to null is off (so that a profile
#: merged over config.yaml, such as config/quick.yaml, can drop one).
CONVERGENCE_VARIANTS = {
    name: dict(overrides)
    for name, overrides in _CONVERGENCE["variants"].items()
    if overrides
} if CONVERGENCE_CASES else {}


def _set_items(overrides):
    """``key=value`` items for ``sandrepro run --set`` (values as JSON, which YAML reads)."""
    return [f"{key}={_json.dumps(value)}" for key, value in overrides.items()]


if CONVERGENCE_VARIANTS:
    for _case in CONVERGENCE_CASES:
        if _case not in CASES:
            sys.exit(f"config error: convergence.cases: {_case!r} is not a configured case "
                     f"(one of {', '.join(CASES)})")
    for _name, _overrides in CONVERGENCE_VARIANTS.items():
        try:
            _apply_overrides(_copy.deepcopy(dict(config)), _set_items(_overrides))
        except sandrepro_config.ConfigError as _exc:
            sys.exit(f"config error: convergence.variants.{_name}: {_exc}")


def convergence_runs():
    """Run files of the convergence variants, case by case (config order)."""
    return [f"results/convergence/{case}/{variant}.nc"
            for case in CONVERGENCE_CASES for variant in CONVERGENCE_VARIANTS]


def convergence_bases():
    """The base runs the variants are compared with (none when there are no variants)."""
    return [RUN_FILE.format(case=c) for c in CONVERGENCE_CASES] if CONVERGENCE_VARIANTS else []


def convergence_params():
    """What the report needs to label the variants."""
    return {"cases": CONVERGENCE_CASES if CONVERGENCE_VARIANTS else [],
            "variants": CONVERGENCE_VARIANTS, "tolerance": _CONVERGENCE["tolerance"]}


def convergence_targets():
    return convergence_runs()


# The run remeshes the case from the variant's config (no --mesh): a variant may change the
# particle mesh; the case mesh is an input only so that meshing errors show up first.
rule convergence_run:
    input:
        config="results/config.yaml",
        mesh="results/meshes/cases/{case}.vtu",
        warm="results/.numba_warm",
    output:
        run="results/convergence/{case}/{variant}.nc",
    params:
        solver_hash=SOLVER_HASH,
        sets=lambda wc: " ".join(
            f"--set {_shlex.quote(item)}" for item in _set_items(CONVERGENCE_VARIANTS[wc.variant])
        ),
    wildcard_constraints:
        variant="|".join(CONVERGENCE_VARIANTS) or "NONE",
    threads: 1
    resources:
        runtime=480,
    benchmark:
        "results/benchmarks/convergence/{case}/{variant}.tsv"
    log:
        "logs/convergence/{case}/{variant}.log",
    message:
        "Rerunning case {wildcards.case} for the convergence variant {wildcards.variant}: "
        "{params.sets}"
    shell:
        "NUMBA_NUM_THREADS={threads} sandrepro --config {input.config} run {wildcards.case} "
        "{params.sets} --no-progress --json -o {output.run} > {log} 2>&1"


rule convergence:
    input:
        convergence_runs(),
