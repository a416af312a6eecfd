"""What a session writes while it trains, written so that a kill at any moment loses nothing.

SB3 writes its logs in place: ``CSVOutputFormat`` rewrites the whole of
``progress.csv`` when a new column appears, ``CheckpointCallback`` and
``EvalCallback`` write their files directly. A SIGKILL in the middle leaves a
cut file. The classes here write the same content, but every rewrite goes to
a temporary file renamed over the old one
(:func:`~train.common.files.atomic_replace`): a reader, or the next
``--resume``, sees the old file or the new one.

=================================  ==========================================================
:class:`ProgressCSVOutputFormat`   ``progress.csv``: rows appended, a new column added to the
                                   header and every earlier row in one atomic rewrite
:class:`RunCheckpointCallback`     ``checkpoints/``: the statistics first, then the model,
                                   each file whole
:class:`SessionEvalCallback`       the session's ``evaluations*.npz`` rewritten whole (with
                                   each episode's yaw-rate NRMSE: the learning curve);
                                   same episodes every time (reseeded); ``best/``
                                   compared against the best of every earlier session too
=================================  ==========================================================
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
from stable_baselines3.common.logger import CSVOutputFormat, filter_excluded_keys

from train.common.files import atomic_replace

__all__ = ["ProgressCSVOutputFormat", "RunCheckpointCallback", "SessionEvalCallback"]


class ProgressCSVOutputFormat(CSVOutputFormat):
    """SB3's CSV log whose header extensions are atomic rewrites (the same file content).

    Parameters
    ----------
    filename : str
        The CSV file (created; it must not exist).
    """

    def __init__(self, filename: str) -> None:
        super().__init__(filename)
        self.path = Path(filename)

    def write(
        self, key_values: dict[str, Any], key_excluded: dict[str, tuple[str, ...]], step: int = 0
    ) -> None:
        """Append one row; a new column first rewrites the file (header and rows) atomically."""
        values = filter_excluded_keys(key_values, key_excluded, "csv")
        extra_keys = values.keys() - self.keys
        if extra_keys:
            self.keys.extend(extra_keys)
            self.file.seek(0)
            lines = self.file.readlines()
            pad = self.separator * len(extra_keys)
            text = self.separator.join(self.keys) + "\n"
            text += "".join(line[:-1] + pad + "\n" for line in lines[1:])

            def rewrite(tmp: Path) -> None:
                tmp.write_text(text)

            atomic_replace(self.path, rewrite)
            self.file.close()
            self.file = self.path.open("a+")
        super().write(values, {}, step)  # no new key now: SB3 appends the row


class RunCheckpointCallback(CheckpointCallback):
    """``CheckpointCallback`` that writes each checkpoint file whole, statistics first.

    A ``model_<steps>_steps.zip`` that exists is complete and, when the run
    normalizes, has its ``model_vecnormalize_<steps>_steps.pkl`` beside it.
    Parameters as :class:`~stable_baselines3.common.callbacks.CheckpointCallback`.
    """

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq != 0:
            return True
        normalizer = self.model.get_vec_normalize_env()
        if self.save_vecnormalize and normalizer is not None:
            path = self._checkpoint_path("vecnormalize_", extension="pkl")
            atomic_replace(path, lambda tmp: normalizer.save(str(tmp)))
        if (
            self.save_replay_buffer
            and hasattr(self.model, "replay_buffer")
            and self.model.replay_buffer is not None
        ):
            path = self._checkpoint_path("replay_buffer_", extension="pkl")
            atomic_replace(path, lambda tmp: self.model.save_replay_buffer(str(tmp)))
        atomic_replace(
            self._checkpoint_path(extension="zip"), lambda tmp: self.model.save(str(tmp))
        )
        return True


class SessionEvalCallback(EvalCallback):
    """The evaluation callback of one session (see the module docs).

    Parameters
    ----------
    eval_env : VecEnv
        The evaluation env.
    evaluations : Path
        The session's log (``evaluations.npz``, ``evaluations_<k>.npz``).
    best_model : Path
        ``best/best_model.zip``, replaced (whole) by each better model.
    reseed : int
        Seed the evaluation env gets before every evaluation (same episodes).
    best_so_far : float
        Best mean return of earlier sessions (``-inf`` for the first): the
        best model is replaced only by a better one.
    **kwargs
        :class:`~stable_baselines3.common.callbacks.EvalCallback` arguments
        (not ``log_path`` nor ``best_model_save_path``).
    """

    def __init__(
        self,
        eval_env: Any,
        *,
        evaluations: Path,
        best_model: Path,
        reseed: int,
        best_so_far: float,
        **kwargs: Any,
    ) -> None:
        super().__init__(eval_env, log_path=str(evaluations.parent), **kwargs)
        self.evaluations = Path(evaluations)
        self.best_model = Path(best_model)
        self.reseed = reseed
        self.best_mean_reward = float(best_so_far)
        # SB3 writes np.savez(log_path) (adding ".npz"): a temporary, renamed after.
        self.log_path = str(self.evaluations.with_name(f".{self.evaluations.stem}.tmp"))
        self.evaluations_nrmse: list[list[float]] = []
        self._squares: dict[int, list[float]] = {}
        self._episode_nrmse: list[float] = []

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        # Per env, the sums of (r - r_ref)^2 and r_ref^2 over its episode: its NRMSE.
        super()._log_success_callback(locals_, globals_)
        info, i = locals_["info"], int(locals_["i"])
        if "yaw_rate" not in info:
            return
        sums = self._squares.setdefault(i, [0.0, 0.0])
        r, r_ref = float(info["yaw_rate"]), float(info["yaw_rate_ref"])
        sums[0] += (r - r_ref) ** 2
        sums[1] += r_ref**2
        if locals_["done"]:
            self._episode_nrmse.append(float(np.sqrt(sums[0] / sums[1])) if sums[1] else np.nan)
            self._squares.pop(i)

    def _init_callback(self) -> None:
        super()._init_callback()
        self.best_model.parent.mkdir(parents=True, exist_ok=True)

    def _on_step(self) -> bool:
        evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
        if evaluating:
            self.eval_env.seed(self.reseed)
            self._squares, self._episode_nrmse = {}, []
        best_before = self.best_mean_reward
        keep_going = super()._on_step()  # evaluates, logs, updates best_mean_reward
        written = Path(f"{self.log_path}.npz")
        if evaluating and written.is_file():
            # SB3's arrays, plus each evaluation's episode NRMSEs.
            self.evaluations_nrmse.append(self._episode_nrmse[: self.n_eval_episodes])
            with np.load(written) as data:
                arrays = {k: data[k] for k in data.files}
            arrays["nrmse"] = np.array(self.evaluations_nrmse, dtype=float)
            np.savez(written, **arrays)
            os.replace(written, self.evaluations)
            if self.evaluations_nrmse[-1]:
                self.logger.record("eval/nrmse", float(np.mean(self.evaluations_nrmse[-1])))
        if evaluating and self.best_mean_reward > best_before:
            atomic_replace(self.best_model, lambda tmp: self.model.save(str(tmp)))
        return keep_going
