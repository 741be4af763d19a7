"""Rule effective_config: the validated config (defaults filled) as YAML, atomically."""

import yaml

from sandrepro.config import validate
from sandrepro.io.atomic import rule_log, write_text

snakemake = snakemake  # noqa: F821  (injected by Snakemake)

with rule_log(snakemake.log[0]):
    config = validate(snakemake.params.config)
    write_text(yaml.safe_dump(config, sort_keys=False), snakemake.output[0])
