"""Rule effective_config: the validated config (defaults filled) as YAML, atomically."""

import yaml

from sandrepro.config import validate
from sandrepro.io.atomic import atomic_path, rule_log

snakemake = snakemake  # noqa: F821  (injected by Snakemake)

with rule_log(snakemake.log[0]):
    config = validate(snakemake.params.config)
    with atomic_path(snakemake.output[0]) as tmp:
        tmp.write_text(yaml.safe_dump(config, sort_keys=False))
