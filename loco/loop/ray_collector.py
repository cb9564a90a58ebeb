"""`collector=ray`: TorchRL's RayCollector with N remote workers over the batched worlds.

Each worker is a Ray actor running one TorchRL `Collector` on the run's env factory
(`Run.env_fn()`, so `env.num_worlds` worlds per worker). The collector runs in sync mode:
one learner batch is `frames_per_batch / num_workers` frames from every worker, stacked
and flattened to `[num_workers * num_worlds, T]` (a row is one world's time sequence, at
the same row index every batch, as the segment buffer needs). Batches come back to the
learner, which checks them and extends its own replay buffer, so recipes do not change.
`update_policy_weights_()` pushes the learner policy's current weights to every worker
(TorchRL's `RayWeightSyncScheme`).

A worker that dies (node lost, process killed) stops the run with `RayWorkerLostError`,
which names the run folder to resume from: the default weight scheme keeps a fixed
torch.distributed group with one rank per worker, so a restarted actor could not rejoin it.
Resume (`resume=<run dir>`) restarts from the last checkpoint with fresh workers; metrics
rows past that checkpoint are dropped and written again.

Ray is imported only here, and only when `collector.name=ray`.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Callable, Iterator
from datetime import timedelta
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import EnvBase

INSTALL_HINT = 'pip install -e ".[ray]"'


class RayWorkerLostError(RuntimeError):
    """A Ray collector worker died; the run stops and resumes from its last checkpoint."""


def import_ray() -> Any:
    """`import ray`, or an ImportError that says how to install it."""
    try:
        import ray
    except ImportError as err:
        raise ImportError(
            f"collector=ray needs Ray, which is not installed: {INSTALL_HINT} "
            "(or choose collector=sync / collector=multi)."
        ) from err
    return ray


def ray_init_kwargs(ccfg: DictConfig) -> dict[str, Any]:
    """`ray.init` arguments: a private single-node cluster on this machine for `address: ""`
    (Ray 2.61 advertises the machine's IP, not 127.0.0.1, and `ray.init` cannot change that:
    it maps a loopback `_node_ip_address` back to that IP), else join the cluster there."""
    address = str(ccfg.get("address") or "")
    kwargs: dict[str, Any] = {
        "log_to_driver": bool(ccfg.get("log_to_driver", False)),
        "logging_level": "warning",
        "ignore_reinit_error": True,
    }
    if ccfg.get("runtime_env"):
        kwargs["runtime_env"] = OmegaConf.to_container(ccfg.runtime_env, resolve=True)
    if address:
        kwargs["address"] = address
        return kwargs
    local = ccfg.get("local") or {}
    workers, per_worker = int(ccfg.num_workers), float(ccfg.get("num_cpus_per_worker", 1))
    num_cpus = local.get("num_cpus") or max(1, round(workers * per_worker))
    kwargs.update(
        address="local",
        num_cpus=int(num_cpus),
        num_gpus=0 if not torch.cuda.is_available() else None,
        object_store_memory=int(local.get("object_store_memory_mb", 200)) * 1024**2,
        include_dashboard=bool(local.get("include_dashboard", False)),
    )
    return kwargs


def connect(ccfg: DictConfig) -> Any:
    """Start or join the Ray cluster once per process (later collectors reuse it)."""
    ray = import_ray()
    if not ray.is_initialized():
        kwargs = ray_init_kwargs(ccfg)
        if kwargs.get("address") == "local":
            # Ray starts workers at nice 15; a sampler at that priority starves behind the
            # learner (minutes to start on a busy 2-core machine). The raylet reads this.
            niceness = (ccfg.get("local") or {}).get("worker_niceness", 0)
            os.environ.setdefault("RAY_worker_niceness", str(int(niceness)))
        try:
            ray.init(**kwargs)
        except ConnectionError as err:
            raise ConnectionError(
                f"collector.address={kwargs.get('address')!r}: no Ray cluster answers there. "
                "Start one with `ray start --head` (then collector.address=auto or "
                "<head ip>:6379), or leave collector.address empty for a local one."
            ) from err
    return ray


def _run_dir_hint() -> str:
    try:
        from hydra.core.hydra_config import HydraConfig

        return str(HydraConfig.get().runtime.output_dir)
    except Exception:  # not running under Hydra
        return "<run dir>"


def _flatten_workers(batch: TensorDictBase) -> TensorDictBase:
    """`[W, N, T]` (batched worlds) -> `[W*N, T]`; `[W, T]` stays as it is."""
    if batch.ndim == 3:
        return batch.reshape(batch.shape[0] * batch.shape[1], batch.shape[2])
    return batch


def make_ray_collector(
    cfg: DictConfig,
    env_fn: Callable[[], EnvBase],
    policy: TensorDictModuleBase,
    *,
    frames_per_batch: int,
    total_frames: int,
    init_random_frames: int,
    device: torch.device,
    collector_kwargs: dict[str, Any],
):
    """Build the RayCollector subclass below for one run segment (see module docstring)."""
    ccfg = cfg.collector
    workers = int(ccfg.num_workers)
    per_worker = frames_per_batch // workers
    if workers < 1 or frames_per_batch % workers:
        raise ValueError(
            f"collector=ray: frames_per_batch={frames_per_batch} must be a positive multiple "
            f"of collector.num_workers={workers} (each worker gives an equal share)."
        )
    if ccfg.get("frames_per_worker") not in (None, per_worker):
        raise ValueError(
            f"collector.frames_per_worker={ccfg.frames_per_worker} but frames_per_batch="
            f"{frames_per_batch} / num_workers={workers} = {per_worker}; set frames_per_batch="
            f"{int(ccfg.frames_per_worker) * workers} or drop frames_per_worker."
        )
    ray = connect(ccfg)
    from torchrl.collectors import Collector
    from torchrl.collectors.distributed import RayCollector
    from torchrl.weight_update import _ray as ray_weights

    # TorchRL waits 60 s (a module constant) for workers to join the weight-sync group;
    # workers importing torch + MuJoCo on a busy machine can take longer.
    wait_s = float(ccfg.get("connect_timeout_s", 300))
    ray_weights._DIST_TIMEOUT = timedelta(seconds=wait_s)

    class LocoRayCollector(RayCollector):
        """RayCollector whose batches are flattened over workers and moved to the learner
        device, whose weight pushes always read the learner's live policy, and whose
        worker deaths raise RayWorkerLostError."""

        learner_policy: TensorDictModuleBase

        def iterator(self) -> Iterator[TensorDictBase]:
            try:
                for batch in super().iterator():
                    yield _flatten_workers(batch).to(device)
            except ray.exceptions.RayActorError as err:
                self._lost(err)

        def update_policy_weights_(self, policy_or_weights: Any = None, **kwargs: Any) -> None:
            if policy_or_weights is None:
                policy_or_weights = TensorDict.from_module(self.learner_policy).data.cpu()
            self._check_alive()  # a dead rank would block the torch.distributed send
            try:
                super().update_policy_weights_(policy_or_weights, **kwargs)
            except ray.exceptions.RayActorError as err:  # died while acknowledging
                self._lost(err)
            except RuntimeError:  # gloo timeout/reset: a worker died during the send?
                self._check_alive()
                raise

        def _check_alive(self) -> None:
            try:
                ray.get([c.__ray_ready__.remote() for c in self.remote_collectors],
                        timeout=wait_s)
            except (ray.exceptions.RayActorError, ray.exceptions.GetTimeoutError) as err:
                self._lost(err)

        def _lost(self, err: BaseException) -> None:
            try:
                self.shutdown()
            except Exception:  # the cluster may be half gone; the error below matters
                pass
            run_dir, cause = _run_dir_hint(), (str(err).strip().splitlines() or [""])[0]
            raise RayWorkerLostError(
                f"a Ray collector worker died ({type(err).__name__}: {cause}). The "
                f"run stops here; its last checkpoint is in {run_dir}/checkpoints. Continue "
                f"with `python -m loco.train resume={run_dir}` (fresh workers; metrics rows "
                "after the checkpoint are written again)."
            ) from err

    # Workers run on CPU unless they reserve GPUs; the learner's module may be on CUDA.
    on_cpu = all(p.device.type == "cpu" for p in policy.parameters())
    worker_policy = policy if on_cpu else copy.deepcopy(policy).to("cpu")
    worker_device = "cuda" if float(ccfg.get("num_gpus_per_worker") or 0) > 0 else "cpu"
    remote = {"num_cpus": float(ccfg.get("num_cpus_per_worker", 1)),
              "num_gpus": float(ccfg.get("num_gpus_per_worker") or 0)}
    collector = LocoRayCollector(
        [env_fn] * workers,
        worker_policy,
        frames_per_batch=frames_per_batch,
        total_frames=total_frames,
        init_random_frames=int(init_random_frames),
        collector_class=Collector,
        collector_kwargs=dict(collector_kwargs),
        remote_configs=remote,
        sync=True,
        device=worker_device,
        storing_device="cpu",
    )
    collector.learner_policy = policy
    collector.update_policy_weights_()  # connect the weight scheme before the first batch
    return collector


def ray_worker_pids(collector: Any) -> list[int]:
    """OS process id of each worker actor (for tests and debugging)."""
    ray = import_ray()
    return ray.get([c.__ray_call__.remote(lambda self: os.getpid())
                    for c in collector.remote_collectors])
