"""`roblm train`: fine-tune (or train from a preset) a GPT-2 causal LM on a prepared RobLM dataset."""
from __future__ import annotations

import json
import math
import random
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from safetensors.torch import load_file, save_file
from transformers import get_linear_schedule_with_warmup

from roblm import storage
from roblm.progress import progress
from roblm.planners.lm.model import LoadedModel, build_model, encode_sample, load_checkpoint, load_pretrained, save_checkpoint, train_tokenizer
from roblm.dataset.samples import context_column, prompt
from roblm.planners.lm.options import TrainOptions  # noqa: F401  (roblm.planners.lm.train.TrainOptions)

RESUME = ".resume"   # <ckpt>.resume/ beside the exported model: weights, optimizer, scheduler and RNG state


def _texts(df: pd.DataFrame, col: str | None, instructions: str) -> list[tuple[str, str, str, str]]:
    """(goal, context, plan, steps) per row, as the model reads and writes them."""
    out = []
    for r in df.to_dict("records"):
        goal, context, steps = prompt(r, col, instructions)
        out.append((goal, context, r["plan"], steps))
    return out


def _batches(lengths: list[int], batch_size: int, rng: random.Random) -> list[list[int]]:
    """Shuffled batches of similar length (sorted within windows of 50 batches) to waste little padding."""
    idx = list(range(len(lengths)))
    rng.shuffle(idx)
    out = []
    window = batch_size * 50
    for w in range(0, len(idx), window):
        chunk = sorted(idx[w:w + window], key=lambda i: lengths[i])
        out += [chunk[k:k + batch_size] for k in range(0, len(chunk), batch_size)]
    rng.shuffle(out)
    return out


def collate(samples: list[tuple[list[int], int]], pad_id: int, loss: str, device=None) -> dict[str, torch.Tensor]:
    n = max(len(ids) for ids, _ in samples)
    input_ids = torch.full((len(samples), n), pad_id, dtype=torch.long)
    labels = torch.full((len(samples), n), -100, dtype=torch.long)
    mask = torch.zeros((len(samples), n), dtype=torch.long)
    for r, (ids, n_prompt) in enumerate(samples):
        t = torch.tensor(ids)
        input_ids[r, :len(ids)] = t
        mask[r, :len(ids)] = 1
        start = n_prompt if loss == "plan" else 1
        labels[r, start:len(ids)] = t[start:]
    return {k: v.to(device) if device is not None else v
            for k, v in {"input_ids": input_ids, "attention_mask": mask, "labels": labels}.items()}


@torch.no_grad()
def evaluation_loss(m: LoadedModel, samples: list[tuple[list[int], int]], batch_size: int, loss: str) -> float:
    """Mean loss per predicted token (plan tokens, or all) over `samples`."""
    m.model.eval()
    total, count = 0.0, 0
    for k in range(0, len(samples), batch_size):
        b = collate(samples[k:k + batch_size], m.tokenizer.pad_token_id, loss, m.model.device)
        n = int((b["labels"][:, 1:] != -100).sum())
        total += float(m.model(**b).loss) * n
        count += n
    m.model.train()
    return total / max(count, 1)


def train(opts: TrainOptions) -> dict:
    """Train, evaluate on valid_seen each epoch, checkpoint (resumable); returns the run's record."""
    if opts.threads:
        torch.set_num_threads(opts.threads)
    random.seed(opts.seed)
    np.random.seed(opts.seed)
    torch.manual_seed(opts.seed)
    t0 = time.perf_counter()
    col = context_column(opts.context, opts.symbols)
    train_texts, valid_texts, valid_df = _texts_of(opts, col)
    out = Path(opts.out)
    resume_dir = out.with_name(out.name + RESUME)   # beside the export, so the checkpoint folder is the model alone
    pretrained = opts.model is not None
    epochs = opts.epochs if opts.epochs is not None else (2.0 if pretrained else 4.0)
    lr = opts.lr if opts.lr is not None else (5e-5 if pretrained else 1e-3)
    m = _starting_model(opts, resume_dir, train_texts)
    enc = lambda texts: [encode_sample(m.tokenizer, g, c, p, s) for g, c, p, s in texts]   # noqa: E731
    train_s = [s for s in enc(train_texts) if len(s[0]) <= opts.max_length]
    valid_s = [s for s in enc(valid_texts) if len(s[0]) <= opts.max_length]
    per_epoch = math.ceil(len(train_s) / opts.batch_size)
    total_steps = max(1, int(per_epoch * epochs))
    m.model.to(opts.device or ("cuda" if torch.cuda.is_available() else "cpu"))
    m.model.train()
    optim, sched = _optimizer(m.model, opts, lr, total_steps)
    step, history = 0, []
    if (resume_dir / "optimizer.safetensors").is_file():
        state = json.loads((resume_dir / "state.json").read_text())
        step, history = state["step"], state["history"]
        _load_optimizer(optim, resume_dir / "optimizer.safetensors", state["optimizer"])
        sched.load_state_dict(state["scheduler"])
    training = {**asdict(opts), "epochs": epochs, "lr": lr, "total_steps": total_steps, "source": m.source,
                "context_column": col, "train_samples": len(train_s), "dropped_too_long": len(train_texts) - len(train_s)}
    # the steps this call makes: --max-steps stops before the schedule's end (which stays what it was set for)
    bar = progress(total=min(total_steps, opts.max_steps or total_steps), initial=step, desc="train",
                   enabled=opts.progress)
    fit = _Fit(m, opts, train_s, per_epoch, total_steps, optim, sched, bar, t0)
    stopped_early, epoch, loss = False, step // per_epoch, torch.tensor(float("nan"))
    while step < total_steps and not stopped_early:
        step, stopped_early, loss = fit.epoch(epoch, step, loss)
        epoch += 1
        ev = evaluation_loss(m, valid_s, opts.batch_size, opts.loss) if valid_s else float("nan")
        history.append({"epoch": epoch, "step": step, "train_loss": loss.item(), "valid_seen_loss": ev,
                        "seconds": round(time.perf_counter() - t0, 1)})
        _save_resume(m, optim, sched, step, history, resume_dir, training)
    bar.close()
    training |= {"steps_done": step, "history": history, "stopped_early": stopped_early,
                 "seconds": round(time.perf_counter() - t0, 1)}
    if opts.card_samples and len(valid_df):
        training["measured"] = measured_accuracy(m, valid_df.head(opts.card_samples).to_dict("records"), col,
                                                 opts.instructions)
    save_checkpoint(m, out, training)
    return training


def _texts_of(opts: TrainOptions, col: str | None) -> tuple[list, list, pd.DataFrame]:
    """The training split's samples (a seeded subsample with --max-train-samples), the first --eval-samples of
    valid_seen, and valid_seen's rows (for the model card)."""
    data = Path(opts.data)
    train_df = storage.read_parquet(data / "train.parquet")
    if opts.max_train_samples:
        train_df = train_df.sample(n=min(opts.max_train_samples, len(train_df)), random_state=opts.seed)
    valid_df = (storage.read_parquet(data / "valid_seen.parquet") if (data / "valid_seen.parquet").is_file()
                else train_df[:0])
    return (_texts(train_df, col, opts.instructions), _texts(valid_df, col, opts.instructions)[: opts.eval_samples],
            valid_df)


def _starting_model(opts: TrainOptions, resume_dir: Path, train_texts: list) -> LoadedModel:
    """A stopped run's model, else the pretrained weights, else a preset built with a tokenizer trained on the
    training texts."""
    if (resume_dir / "model.safetensors").is_file():
        return load_checkpoint(resume_dir)[0]
    if opts.model is not None:
        return load_pretrained(opts.model, opts.symbol_tokens)
    tok = train_tokenizer((f"{g} {s} {c} {p}" for g, c, p, s in train_texts), opts.vocab_size, opts.symbol_tokens)
    return LoadedModel(build_model(opts.model_config, tok, n_positions=max(opts.max_length, 64), seed=opts.seed),
                       tok, opts.model_config)


def _optimizer(model, opts: TrainOptions, lr: float, total_steps: int):
    """AdamW (no weight decay on biases and norms) with a linear schedule after --warmup."""
    no_decay = [p for n, p in model.named_parameters() if p.ndim < 2]
    decay = [p for n, p in model.named_parameters() if p.ndim >= 2]
    optim = torch.optim.AdamW([{"params": decay, "weight_decay": opts.weight_decay},
                               {"params": no_decay, "weight_decay": 0.0}], lr=lr)
    return optim, get_linear_schedule_with_warmup(optim, int(opts.warmup * total_steps), total_steps)


@dataclass
class _Fit:
    """What an epoch of optimizer steps works with."""

    m: LoadedModel
    opts: TrainOptions
    train_s: list
    per_epoch: int
    total_steps: int
    optim: object
    sched: object
    bar: object
    t0: float

    def epoch(self, epoch: int, step: int, loss):
        """Epoch `epoch`'s steps from `step` (a resumed run's earlier ones skipped): the step reached, whether
        --max-minutes or --max-steps stopped it, the last loss."""
        opts, model = self.opts, self.m.model
        order = _batches([len(s[0]) for s in self.train_s], opts.batch_size, random.Random(opts.seed + epoch))
        for b_idx, batch in enumerate(order):
            if epoch * self.per_epoch + b_idx < step:
                continue   # resumed: these were done
            if step >= self.total_steps:
                break
            b = collate([self.train_s[i] for i in batch], self.m.tokenizer.pad_token_id, opts.loss, model.device)
            loss = model(**b).loss
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
            self.optim.step()
            self.sched.step()
            self.optim.zero_grad(set_to_none=True)
            step += 1
            self.bar.update(1)
            self.bar.set_postfix(loss=f"{loss.item():.3f}")
            if (opts.max_minutes and time.perf_counter() - self.t0 > opts.max_minutes * 60) or \
                    (opts.max_steps and step >= opts.max_steps):
                return step, True, loss
        return step, False, loss


def measured_accuracy(m: LoadedModel, rows: list[dict], col: str | None, instructions: str) -> dict:
    """The paper's accuracies of greedy plans on valid_seen rows (the first N, so every checkpoint is measured
    on the same ones), for the model card."""
    from roblm.dataset.plan import parse_plan, plan_accuracy
    from roblm.planners.lm.generate import generate_for
    from roblm.planners.lm.options import GenerationConfig
    was_training = m.model.training
    m.model.eval()
    texts, seconds = generate_for(m, rows, col, GenerationConfig(), frozenset(), instructions)
    m.model.train(was_training)
    acc = [plan_accuracy(parse_plan(t[0]).plan, parse_plan(r["plan"]).plan) for t, r in zip(texts, rows)]
    mean = lambda k: round(sum(getattr(a, k) for a in acc) / len(acc), 4)
    return {"split": "valid_seen", "samples": len(acc), "decoding": "greedy", "action_acc": mean("action"),
            "argument_acc": mean("argument"), "full_acc": mean("full"), "seconds": round(seconds, 1)}


def _save_resume(m: LoadedModel, optim, sched, step: int, history: list, folder: Path, training: dict) -> None:
    save_checkpoint(m, folder, training)
    tensors, meta = {}, {"param_groups": optim.state_dict()["param_groups"], "keys": {}}
    for pid, st in optim.state_dict()["state"].items():
        for k, v in st.items():
            if torch.is_tensor(v):
                tensors[f"{pid}.{k}"] = v.detach().cpu().contiguous()
            else:
                meta["keys"][f"{pid}.{k}"] = v
    # Written beside, then renamed: a run killed mid-write leaves the previous resume point intact.
    tensors["__torch_rng__"] = torch.get_rng_state()   # dropout continues exactly where it stopped
    save_file(tensors, str(folder / "optimizer.safetensors.tmp"))
    (folder / "state.json.tmp").write_text(json.dumps({"step": step, "history": history, "optimizer": meta,
                                                       "scheduler": sched.state_dict()}))
    (folder / "optimizer.safetensors.tmp").replace(folder / "optimizer.safetensors")
    (folder / "state.json.tmp").replace(folder / "state.json")


def _load_optimizer(optim, path: Path, meta: dict) -> None:
    tensors = load_file(str(path))
    torch.set_rng_state(tensors.pop("__torch_rng__"))
    state: dict[int, dict] = {}
    for key, v in list(tensors.items()) + list(meta["keys"].items()):
        pid, k = key.split(".", 1)
        state.setdefault(int(pid), {})[k] = v
    optim.load_state_dict({"state": state, "param_groups": meta["param_groups"]})
