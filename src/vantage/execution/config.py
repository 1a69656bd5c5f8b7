"""Where a run's jobs go: ``ExecutionConfig`` (local processes or a Ray cluster, workers, job environment)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import BaseModel, ConfigDict, Field

if TYPE_CHECKING:
    pass


class ExecutionConfig(BaseModel):
    """Where jobs run: ``local`` processes or a ``ray`` cluster, and how many at once."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    executor: Literal["local", "ray"] = "local"
    workers: int = Field(2, ge=1, description="local: processes; ray: most jobs in flight")
    ray_address: str | None = Field(
        None, description='None: start a local Ray instance; "auto" or "ray://host:port": join a cluster'
    )
    cpus_per_job: float = Field(1.0, gt=0, description="Ray CPUs reserved per job")
    gpus_per_job: float = Field(0.0, ge=0, description="Ray GPUs reserved per job")
    env: dict[str, str] = Field(default_factory=dict, description="extra environment variables for every job process")
