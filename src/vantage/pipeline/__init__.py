"""The end-to-end study: config → demos → π0 → viewpoint search → final evaluation → report."""

from vantage.pipeline.config import RunConfig, load_config

__all__ = ["RunConfig", "load_config"]
