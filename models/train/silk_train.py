#!/usr/bin/python3
"""SILK trainer: train the network, export model files, score them on the benchmark.

    silk_train.py train  --data DIR --out RUN [--preset small] [--steps N] [--resume [CKPT]] ...
    silk_train.py export CKPT_OR_MODEL --out FILE.safetensors [--onnx FILE.onnx]
    silk_train.py eval   --model FILE.safetensors --data DIR --split test-takes|test-styles [--json]
    silk_train.py average CKPT CKPT... --out CKPT
    silk_train.py fixture [--out models/fixtures] [--data samples/bandai]

Several processes: /usr/bin/python3 -m torch.distributed.run --nproc_per_node N silk_train.py train ...
(gloo on CPU, nccl on GPU; the global batch is split evenly over the processes).

Every feature comes from the C++ core through its Python extension `silk_core` (built into
<build>/python; --core-path or $SILK_PYTHON_BUILD, default build/release/python). Python only
moves arrays, trains and writes files. Choices and their reasons: models/train/README.md.

Training, in short (paper §3.2, §4; docs/features.md, docs/benchmarks.md):
  data      Bandai Namco train split minus the validation files (dataset-2, ID ≡ 5 mod 10),
            with --mirror also each file's left/right mirror (docs/features.md, "Mirroring"),
            with --arm-turns also each file with its upper arms turned (docs/features.md, "Arm turns"),
            windows of 42 frames at offset 5 (10 context + up to 30 missing + target + 1).
  batch     64 windows; one transition length L uniform in 5..30 per batch (--long-gaps: 31..45
            for a share of them, windows of 57 frames); the first
            10 + L + 2 frames of each window; missing tokens zero in normalised space.
  loss      one L1 over every output feature of the missing tokens (normalised space);
            --unit-6d W adds W times rotation_degeneracy (the decoded 6D columns' distance
            from unit length and from a right angle), against end-joint flips.
  output    --output absolute (the paper's: the missing frames' features) or
            interpolation-residual (their difference to the gap's linear blend, features.hpp).
  optimiser AdamW (0.9, 0.999), eps 1e-8, weight decay 0 by default; Noam schedule
            lr = base · min(s · W^-1.5, s^-0.5) for optimiser step s = 1, 2, ...
  order     batch contents and L are a function of (seed, step) alone, so a resumed run
            sees exactly the batches the uninterrupted run would have seen.
  selection every --val-every steps on the validation files with the core's benchmark
            (L2P statistics from the remaining train files) at L = 5, 15, 30, 45; the best
            checkpoint has the lowest L2P + L2Q + 10·NPSS at L = 30 (--hold-out-styles: the
            sum of that score on the validation files and on the held-out styles' takes).
"""
import os

# OpenMP threads that sleep while they wait: on a shared CPU, spinning threads of a busy
# process slowed training by 3-8x (measured). Must be set before torch loads libgomp.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")  # deterministic cuBLAS (GPU)

import argparse
import csv
import datetime
import random
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)

import numpy as np
import torch
import torch.nn.functional as F

import export
from model import PRESETS, SCHEDULES, SilkConfig, SilkTransformer, parameter_count

CONTEXT = 10
TRANSITIONS = (5, 30)  # the paper's training lengths L, uniform, both ends inclusive (§4)
LONG_TRANSITIONS = (31, 45)  # --long-gaps: the share of batches drawn here instead (45: the longest scored)
VAL_LENGTHS = (5, 15, 30, 45)
SELECT_LENGTH = 30
VAL_METRICS = ("L2P", "L2Q", "NPSS", "RS", "POP")  # RS, POP: the benchmark's rotation step and pop share


def log(*args):
    print(*args, file=sys.stderr, flush=True)


def import_core(path=None):
    path = path or os.environ.get("SILK_PYTHON_BUILD") or os.path.join(ROOT, "build", "release", "python")
    sys.path.insert(0, os.path.abspath(path))
    try:
        import silk_core
    except ImportError as e:
        sys.exit(f"silk_train: cannot import the core's extension silk_core from {path} ({e}); "
                 "build it: cmake --build build/release --target silk_core_py")
    return silk_core


# ---- data ---------------------------------------------------------------------------------

def bvh_files(folder):
    """Every .bvh under folder (recursively), sorted by file name."""
    found = [os.path.join(d, f) for d, _, fs in os.walk(folder) for f in fs if f.endswith(".bvh")]
    if not found:
        sys.exit(f"silk_train: no .bvh files under {folder}")
    return sorted(found, key=lambda p: (os.path.basename(p), p))


def is_validation(name):
    """The held-out part of the train split: dataset-2 takes whose ID ≡ 5 (mod 10)."""
    stem = os.path.splitext(os.path.basename(name))[0]
    take = stem.rsplit("_", 1)[-1]
    return stem.startswith("dataset-2_") and take.isdigit() and int(take) % 10 == 5


def benchmark_split(core, dataset, files, test_split="test-takes"):
    """-> (train files, test files) of a benchmark: Bandai Namco by the core's bandai_split,
    LaFAN1 by subject (1-4 train, 5 test; the LaFAN1 test set has one split)."""
    if dataset == "lafan1":
        subject = lambda f: core.lafan1_subject(os.path.basename(f))
        return [f for f in files if subject(f) != "subject5"], [f for f in files if subject(f) == "subject5"]
    split = lambda f: core.bandai_split(os.path.basename(f))
    return [f for f in files if split(f) == "train"], [f for f in files if split(f) == test_split]


def split_files(core, files, dataset="bandai"):
    """-> (train files, validation files): the benchmark's train split, of which a held-out
    part validates. Bandai Namco: is_validation; LaFAN1: every eighth file of subjects 1-4 in
    name order (never subject 5, the test actor: docs/benchmarks.md, "LaFAN1")."""
    train, _ = benchmark_split(core, dataset, files)
    if dataset == "lafan1":
        train = sorted(train, key=os.path.basename)
        return [f for i, f in enumerate(train) if i % 8 != 7], [f for i, f in enumerate(train) if i % 8 == 7]
    return [f for f in train if not is_validation(f)], [f for f in train if is_validation(f)]


def style_of(name):
    """A Bandai Namco dataset-1 take's style ('dataset-1_bow_happy_001' -> 'happy'), else None."""
    stem = os.path.splitext(os.path.basename(name))[0]
    return stem.rsplit("_", 2)[1] if stem.startswith("dataset-1_") and stem.count("_") >= 3 else None


def hold_out_styles(files, styles):
    """-> (files, held out): the takes of `styles` taken out of `files`, to validate on styles the
    network never saw, as the test-styles split does (the paper's benchmark has no such split)."""
    styles = set(styles)
    held = [f for f in files if style_of(f) in styles]
    return [f for f in files if style_of(f) not in styles], held


def window_frames(long_gaps):
    """Frames of a training window: 10 context + the longest L + the target + the frame after it."""
    return CONTEXT + (LONG_TRANSITIONS if long_gaps > 0 else TRANSITIONS)[1] + 2


def batch_plan(seed, step, windows, batch, long_gaps=0.0):
    """Window indices and transition length of global batch `step` (0-based): one shuffle
    per epoch from (seed, epoch), L from (seed, step); nothing else decides the data order.
    `windows`: their number, or the epoch's pool of indices (a window may appear repeatedly).
    L is uniform in TRANSITIONS, or in LONG_TRANSITIONS for a `long_gaps` share of batches:
    the paper trains on 5..30 only, so its L = 45 is extrapolation."""
    pool = np.arange(windows) if np.isscalar(windows) else np.asarray(windows)
    per_epoch = len(pool) // batch
    epoch, k = divmod(step, per_epoch)
    order = pool[np.random.default_rng([seed, epoch]).permutation(len(pool))]
    rng = np.random.default_rng([seed, epoch, k, 7])
    lo, hi = TRANSITIONS
    if long_gaps > 0 and np.random.default_rng([seed, epoch, k, 11]).random() < long_gaps:
        lo, hi = LONG_TRANSITIONS
    L = int(rng.integers(lo, hi + 1))
    return order[k * batch:(k + 1) * batch], L, epoch


REFERENCE_POSES = 64


def reference_poses(statics, arms_turned):
    """The model file's reference poses (the retargeting measures its skeleton on them): the last
    context frame of REFERENCE_POSES training windows evenly spread over those of the takes as
    captured or mirrored (arms turned at random would move the arms' measured frames)."""
    kept = np.flatnonzero(~np.asarray(arms_turned))
    picks = kept[np.linspace(0, len(kept) - 1, min(REFERENCE_POSES, len(kept))).round().astype(int)]
    return np.asarray(statics[picks, CONTEXT - 1], dtype=np.float32)


def epoch_pool(names, window_file, dataset1_repeat):
    """Every window once, Bandai Namco dataset-1 windows `dataset1_repeat` times. Dataset 1
    holds the styles and the varied contents (kicks, punches, dances) but only 7% of the
    windows, so a model trained on the plain mix learns dataset 2's walks and waves best."""
    window_file = np.asarray(window_file)
    if dataset1_repeat <= 1:
        return np.arange(len(window_file))
    styled = np.array([n.startswith("dataset-1_") for n in names])[window_file]
    return np.concatenate([np.arange(len(window_file))]
                          + [np.flatnonzero(styled)] * (dataset1_repeat - 1))


FRESH_WARMUP = 1000  # steps over which a stage started from a model file ramps its lr up


def noam(warmup, fresh_from=None):
    """LambdaLR factor: the optimiser's (k+1)-th step runs at base · min(s·W^-1.5, s^-0.5), s = k+1.
    (TST's LambdaLR starts at s = 0, i.e. lr 0 for its first step; here it starts at s = 1.)
    `fresh_from`: the step at which an optimiser without moments took over (a stage started from
    a model file): its first Adam steps move every weight by about lr, so the rate ramps up."""
    ramp = (lambda s: 1.0) if fresh_from is None else (lambda s: min(1.0, (s - fresh_from) / FRESH_WARMUP))
    return lambda k: min((k + 1) * warmup ** -1.5, (k + 1) ** -0.5) * ramp(k + 1)


def run_model(model, x, device, batch=256):
    """Network outputs for float32 inputs (S, T, d_in) -> numpy (S, T, d_out), in chunks."""
    out = []
    with torch.no_grad():
        for i in range(0, len(x), batch):
            out.append(model(torch.from_numpy(np.ascontiguousarray(x[i:i + batch])).to(device)).float().cpu())
    return torch.cat(out).numpy()


def validate(model, bench, stats, mode, output, device, lengths=VAL_LENGTHS):
    was_training = model.training
    model.eval()
    scores = {L: bench.score(L, run_model(model, bench.model_inputs(L, mode, stats), device), stats, output)
              for L in lengths}
    model.train(was_training)
    return scores


def rotation_degeneracy(out, crops, L, J, output, std, mean):
    """How far the missing frames' decoded 6D rotations are from two orthonormal columns:
    mean |1 - |c1|| + |1 - |c2|| + |c1·c2|. Where the network is unsure of an end joint (a hand
    on motion unlike its training) its L1-trained output falls toward the average of the
    rotations it weighs, near the origin of 6D; Gram-Schmidt then turns noise into the pose, and
    the hand flips 50-65 degrees in a frame (docs/features.md, "Rotations near degenerate").
    out: (B, T, 9J+4) normalised outputs; crops: the windows' static rows (B, frames, 9J+4)."""
    six = slice(4 + 3 * J, 4 + 9 * J)
    pred = out[:, CONTEXT:CONTEXT + L, six] * std[six]
    if output == "interpolation-residual":  # the gap's linear blend, as features.hpp decodes it
        a, b = crops[:, CONTEXT - 1, six], crops[:, CONTEXT + L, six]
        w = torch.arange(1, L + 1, dtype=pred.dtype, device=pred.device).view(1, L, 1) / (L + 1)
        pred = pred + a[:, None] + w * (b - a)[:, None]
    else:
        pred = pred + mean[six]
    m = pred.reshape(pred.shape[0], L, J, 3, 2)  # rows (m00, m01), (m10, m11), (m20, m21)
    c1, c2 = m[..., 0], m[..., 1]
    return ((1 - c1.norm(dim=-1)).abs() + (1 - c2.norm(dim=-1)).abs() + (c1 * c2).sum(-1).abs()).mean()


def selection_score(scores):
    s = scores[SELECT_LENGTH]
    return s["L2P"] + s["L2Q"] + 10.0 * s["NPSS"]


# ---- checkpoints ----------------------------------------------------------------------------

def save_checkpoint(path, **state):
    tmp = path + ".tmp"
    torch.save(state, tmp)
    os.replace(tmp, path)  # never a half-written checkpoint


def rng_states():
    return {"python": random.getstate(), "numpy": np.random.get_state(), "torch": torch.get_rng_state()}


def set_rng_states(s):
    random.setstate(s["python"])
    np.random.set_state(s["numpy"])
    torch.set_rng_state(s["torch"])


def trim_csv(path, last_step):
    """On resume: drop the log rows past the checkpoint (written by the run that stopped)."""
    if not os.path.exists(path):
        return
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    keep = rows[:1] + [r for r in rows[1:] if r and int(r[0]) <= last_step]
    with open(path, "w", newline="") as f:
        csv.writer(f).writerows(keep)


class CsvLog:
    def __init__(self, path, header):
        self.path, fresh = path, not os.path.exists(path)
        self.file = open(path, "a", newline="")
        self.writer = csv.writer(self.file)
        if fresh:
            self.writer.writerow(header)

    def row(self, values):
        self.writer.writerow(values)
        self.file.flush()


# ---- train ----------------------------------------------------------------------------------

def train(args):
    rank, world = int(os.environ.get("RANK", 0)), int(os.environ.get("WORLD_SIZE", 1))
    local_rank = int(os.environ.get("LOCAL_RANK", 0))
    cuda = torch.cuda.is_available() and args.device != "cpu"
    device = torch.device(f"cuda:{local_rank}" if cuda else "cpu")
    if world > 1:
        torch.distributed.init_process_group("nccl" if cuda else "gloo")
    if cuda:
        torch.cuda.set_device(device)
    else:
        local_world = int(os.environ.get("LOCAL_WORLD_SIZE", world))
        torch.set_num_threads(args.threads or max(1, (os.cpu_count() or 1) // local_world))
    torch.use_deterministic_algorithms(True, warn_only=cuda)
    if args.batch % world:
        sys.exit(f"silk_train: batch {args.batch} does not split over {world} processes")
    lead = rank == 0
    say = log if lead else (lambda *a: None)

    # Resume: the checkpoint's settings win over the command line's (but --steps).
    # --init: a new stage that starts from a checkpoint's network, optimiser and schedule
    # (its step count goes on) with this command line's data plan, in a new run folder.
    resume = None
    if args.resume and args.init:
        sys.exit("silk_train: --resume continues a run, --init starts a new stage from one; not both")
    if args.resume or args.init:
        path = args.init or (os.path.join(args.out, "last.pt") if args.resume == "auto" else args.resume)
        if not os.path.exists(path):
            sys.exit(f"silk_train: no checkpoint {path} to {'start from' if args.init else 'resume from'}")
        if args.init and os.path.exists(os.path.join(args.out, "last.pt")):
            sys.exit(f"silk_train: {args.out} already holds a run; --init starts a new one (or --resume it)")
        if args.resume and path.endswith(".safetensors"):
            sys.exit(f"silk_train: {path} is a model file: start a stage from it (--init), a run resumes from a checkpoint")
        resume = (model_file_checkpoint(path) if path.endswith(".safetensors")
                  else torch.load(path, map_location="cpu", weights_only=False))
        saved = resume["args"]
        for k in ("preset", "mode", "seed", "batch", "offset", "warmup", "base_lr", "weight_decay"):
            setattr(args, k, saved[k])
        args.dataset = saved.get("dataset", args.dataset)
        if args.init:
            args.stages = saved.get("stages", []) + [{"from": os.path.basename(path), "step": resume["step"],
                                                       "dataset1_repeat": args.dataset1_repeat,
                                                       "output": args.output, "long_gaps": args.long_gaps,
                                                       **{k: getattr(args, k) for k in ("unit_6d", "mirror", "arm_turns", "hold_out_styles")
                                                          if getattr(args, k)}}]
            say(f"new stage from {path} at step {resume['step']}")
        else:
            args.dataset1_repeat, args.stages = saved.get("dataset1_repeat", 1), saved.get("stages", [])
            args.output = saved.get("output", "absolute")  # checkpoints older than --output
            args.long_gaps, args.fresh_from = saved.get("long_gaps", 0.0), saved.get("fresh_from")
            args.unit_6d, args.mirror = saved.get("unit_6d", 0.0), saved.get("mirror", False)
            args.arm_turns = saved.get("arm_turns", 0.0)
            if args.snapshot_every is None:  # a resumed run keeps its snapshots unless told otherwise
                args.snapshot_every = saved.get("snapshot_every") or 0
            args.hold_out_styles = saved.get("hold_out_styles")
            say(f"resuming {path} at step {resume['step']}")
    # The schedule is the preset's once the preset is known: a resumed run keeps its own total
    # (unless --steps says otherwise), a fresh run or stage takes its preset's.
    sched = SCHEDULES[args.preset]
    args.steps = args.steps or (resume["args"].get("steps") if args.resume else None) or sched["steps"]
    args.warmup = args.warmup or sched["warmup"]
    args.base_lr = args.base_lr or sched["base_lr"]

    core = import_core(args.core_path)
    train_files, val_files = split_files(core, bvh_files(args.data), args.dataset)
    styles_files = []
    if args.hold_out_styles:
        train_files, styles_files = hold_out_styles(train_files, args.hold_out_styles.split(","))
        if not styles_files:
            sys.exit(f"silk_train: no training takes of the styles {args.hold_out_styles} to hold out")
    if args.max_files:
        train_files, val_files = train_files[:args.max_files], val_files[:args.max_files]
        styles_files = styles_files[:args.max_files]
    if not train_files:
        sys.exit(f"silk_train: no training files under {args.data}")
    names = [os.path.basename(f) for f in train_files]
    say(f"reading {len(train_files)} training files ({len(val_files)} validation files held out"
        + (f", and {len(styles_files)} of the styles {args.hold_out_styles})" if styles_files else ")"))
    t0 = time.time()
    window = window_frames(args.long_gaps)
    data = core.TrainingSet(train_files, window=window, offset=args.offset, context=CONTEXT, mirror=args.mirror,
                            arm_turns=args.arm_turns, seed=args.seed)
    statics = data.statics
    windows = len(data)
    pool = epoch_pool(names, data.window_file, args.dataset1_repeat)
    if windows < args.batch:
        sys.exit(f"silk_train: {windows} training windows, fewer than a batch of {args.batch}")
    if resume:
        if not args.init and (resume["data"]["files"] != names or resume["data"]["windows"] != windows):
            sys.exit("silk_train: the data differ from the checkpoint's; cannot resume")
        stats = core.FeatureStats.from_dict(resume["stats"])  # the network was trained with these
    else:
        stats = data.feature_stats(args.mode)
    say(f"{windows} windows of {window} frames at offset {args.offset}, {data.joints} joints, "
        f"features in {time.time() - t0:.1f} s" + (f"; an epoch draws {len(pool)} (dataset 1 ×{args.dataset1_repeat})"
                                                  if len(pool) != windows else ""))

    cfg = PRESETS[args.preset].with_joints(data.joints)
    torch.manual_seed(args.seed)
    random.seed(args.seed)
    np.random.seed(args.seed)
    model = SilkTransformer(cfg).to(device)
    optimiser = torch.optim.AdamW(model.parameters(), lr=args.base_lr, betas=(0.9, 0.999), eps=1e-8,
                                  weight_decay=args.weight_decay)
    step, best = 0, None
    if resume:
        model.load_state_dict(resume["model"])
        step, best = resume["step"], (None if args.init else resume["best"])
        if resume["optimizer"] is None:  # a model file: fresh moments, the schedule at its step
            args.fresh_from = step
            for group in optimiser.param_groups:
                group["initial_lr"] = args.base_lr
    fresh_from = getattr(args, "fresh_from", None)
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimiser, noam(args.warmup, fresh_from),
                                                  last_epoch=step - 1 if fresh_from == step else -1)
    if resume:
        if resume["optimizer"] is not None:
            optimiser.load_state_dict(resume["optimizer"])
            scheduler.load_state_dict(resume["scheduler"])
            set_rng_states(resume["rng"])
    net = model
    if world > 1:
        net = torch.nn.parallel.DistributedDataParallel(model, device_ids=[local_rank] if cuda else None)
    say(f"preset {args.preset}: {parameter_count(cfg):,} parameters, {cfg.n_layer} layers, "
        f"{cfg.n_head} heads, d_model {cfg.d_model}, d_ff {cfg.d_ff}; {world} process(es) on {device}")

    skeleton = export.skeleton_config(data.profile, data.names, data.parents, data.offsets)
    reference = reference_poses(statics, data.window_arms_turned)
    benches = {}  # name -> validation benchmark; the selection score is the sum of theirs
    if lead and val_files and args.val_every:
        t0 = time.time()
        benches["val"] = core.Benchmark(train_files, val_files, protocol=args.dataset)
        if styles_files:
            benches["styles"] = core.Benchmark(train_files, styles_files, protocol=args.dataset)
        say("validation: " + ", ".join(f"{name} {b.windows} windows" for name, b in benches.items())
            + f" ({time.time() - t0:.1f} s)")
    os.makedirs(args.out, exist_ok=True)
    train_csv, val_csv = os.path.join(args.out, "train_log.csv"), os.path.join(args.out, "val_log.csv")
    if lead:
        if resume:
            trim_csv(train_csv, step)
            trim_csv(val_csv, step)
        train_log = CsvLog(train_csv, ["step", "epoch", "loss", "lr", "steps_per_s", "elapsed_s"])
        prefix = lambda name: "" if name == "val" else f"{name}:"  # the first benchmark keeps plain names
        val_log = CsvLog(val_csv, ["step"] + [f"{prefix(n)}{m}@{L}" for n in (benches or {"val": 0})
                                              for L in VAL_LENGTHS for m in VAL_METRICS] + ["score", "best"])

    def checkpoint(path, step_done):
        save_checkpoint(path, step=step_done, args=vars(args), config=cfg.__dict__, model=model.state_dict(),
                        optimizer=optimiser.state_dict(), scheduler=scheduler.state_dict(), rng=rng_states(),
                        data={"seed": args.seed, "files": names, "windows": windows, "offset": args.offset,
                              "window": window, "batch": args.batch, "next_step": step_done},
                        stats=stats.to_dict(), best=best, skeleton=skeleton, reference_poses=reference,
                        elapsed=time.time() - run_start)

    per_rank = args.batch // world
    std_out, mean_out = (torch.tensor(np.asarray(stats.to_dict()[k]), dtype=torch.float32, device=device)
                         for k in ("output_std", "output_mean"))
    loss_sum, loss_count = torch.zeros((), dtype=torch.float64, device=device), 0  # no sync per step
    interval_start, interval_steps = time.time(), 0
    run_start = time.time() - (resume["elapsed"] if resume else 0.0)  # training time, resumes included
    net.train()
    while step < args.steps:
        index, L, epoch = batch_plan(args.seed, step, pool, args.batch, args.long_gaps)
        mine = np.sort(index[rank * per_rank:(rank + 1) * per_rank])
        crops = statics[mine]
        x = torch.from_numpy(core.model_inputs(crops, L, args.mode, stats)).to(device)
        y = torch.from_numpy(core.model_targets(crops, L, stats, output=args.output)).to(device)
        out = net(x)
        loss = F.l1_loss(out[:, CONTEXT:CONTEXT + L], y[:, CONTEXT:CONTEXT + L])
        if args.unit_6d:
            loss = loss + args.unit_6d * rotation_degeneracy(out, torch.from_numpy(crops).to(device, out.dtype), L,
                                                             data.joints, args.output, std_out, mean_out)
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        scheduler.step()
        step += 1
        loss_sum += loss.detach().double()
        loss_count += 1
        interval_steps += 1

        if step % args.log_every == 0 or step == args.steps:
            total = loss_sum.clone()
            if world > 1:
                torch.distributed.all_reduce(total)
            mean_loss = total.item() / (loss_count * world)
            elapsed = time.time() - interval_start
            rate = interval_steps / max(elapsed, 1e-9)
            lr = optimiser.param_groups[0]["lr"]
            left = datetime.timedelta(seconds=round((args.steps - step) / max(rate, 1e-9)))
            say(f"step {step}/{args.steps}  epoch {epoch}  loss {mean_loss:.4f}  lr {lr:.3e}  "
                f"{rate:.2f} steps/s  left {left}")
            if lead:
                train_log.row([step, epoch, f"{mean_loss:.6f}", f"{lr:.6e}", f"{rate:.3f}",
                               f"{time.time() - run_start:.1f}"])
            loss_sum.zero_()
            loss_count, interval_steps, interval_start = 0, 0, time.time()

        if lead and benches and (step % args.val_every == 0 or step == args.steps):
            t0 = time.time()
            scores = {n: validate(model, b, stats, args.mode, args.output, device) for n, b in benches.items()}
            score = sum(selection_score(s) for s in scores.values())
            improved = best is None or score < best["score"]
            if improved:
                best = {"step": step, "score": score, "scores": {str(L): s for L, s in scores["val"].items()}}
                if "styles" in scores:
                    best["styles_scores"] = {str(L): s for L, s in scores["styles"].items()}
                checkpoint(os.path.join(args.out, "best.pt"), step)
            val_log.row([step] + [f"{scores[n][L][m]:.6f}" for n in scores for L in VAL_LENGTHS for m in VAL_METRICS]
                        + [f"{score:.6f}", int(improved)])
            for n, by_length in scores.items():
                say(f"validation ({n}) at step {step}: " + "  ".join(
                    f"L={L} L2P {s['L2P']:.3f} L2Q {s['L2Q']:.3f} NPSS {s['NPSS']:.4f} POP {s['POP']:.3f}"
                    for L, s in by_length.items()))
            say(f"  score {score:.4f}{'  (best)' if improved else ''}  [{time.time() - t0:.1f} s]")
            interval_start += time.time() - t0  # keep steps/s about training

        if lead and (step % args.checkpoint_every == 0 or step == args.steps):
            checkpoint(os.path.join(args.out, "last.pt"), step)
        if lead and args.snapshot_every and step % args.snapshot_every == 0:
            checkpoint(os.path.join(args.out, f"step-{step}.pt"), step)  # kept, for `average`

    if lead:
        source = os.path.join(args.out, "best.pt" if best is not None else "last.pt")
        export_checkpoint(source, os.path.join(args.out, "model.safetensors"))
        say(f"wrote {os.path.join(args.out, 'model.safetensors')} from {source}")
    if world > 1:
        torch.distributed.barrier()
        torch.distributed.destroy_process_group()


def model_file_checkpoint(path):
    """A shipped model file as a checkpoint to start a stage from (--init): its network,
    statistics, settings and step; no optimiser state (the new stage's AdamW starts fresh,
    its Noam schedule at the file's step)."""
    model, config = export.load_model(path)
    t = config["training"]
    if "steps" not in t or "schedule" not in t:
        sys.exit(f"silk_train: {path} does not say how it was trained; cannot start a stage from it")
    args = {"preset": config["preset"], "mode": config["features"]["velocity_mode"], "seed": t["seed"],
            "batch": t["batch"], "offset": t["offset"], "warmup": t["schedule"]["warmup"],
            "base_lr": t["schedule"]["base_lr"], "weight_decay": t["optimizer"]["weight_decay"],
            "stages": t.get("stages", []), "output": config["features"].get("output_mode", "absolute")}
    return {"model": model.state_dict(), "optimizer": None, "step": t["steps"], "args": args, "elapsed": 0.0,
            "stats": {k: np.asarray(v) for k, v in config["normalisation"].items()}}


# ---- export ---------------------------------------------------------------------------------

def export_checkpoint(path, out, onnx=None):
    ckpt = torch.load(path, map_location="cpu", weights_only=False)
    a = ckpt["args"]
    cfg = SilkConfig(**ckpt["config"])
    model = SilkTransformer(cfg)
    model.load_state_dict(ckpt["model"])
    model.eval()
    d = ckpt["data"]
    described = {"bandai": "Bandai Namco Research Motion datasets 1 and 2, train split minus validation "
                           "(dataset-2 takes with ID = 5 mod 10)",
                 "lafan1": "LaFAN1 subjects 1-4 minus validation (every eighth file in name order)"}
    training = {"dataset": described[a.get("dataset", "bandai")],
                "files": len(d["files"]), "windows": d["windows"], "window": d["window"], "offset": d["offset"],
                "steps": ckpt["step"], "batch": d["batch"], "seed": d["seed"], "transition": list(TRANSITIONS),
                "loss": "L1 over the missing tokens' outputs, normalised space"
                        + (f" + {a['unit_6d']} x rotation_degeneracy" if a.get("unit_6d") else ""),
                "optimizer": {"name": "AdamW", "betas": [0.9, 0.999], "eps": 1e-8,
                              "weight_decay": a["weight_decay"]},
                "schedule": {"name": "noam", "base_lr": a["base_lr"], "warmup": a["warmup"]},
                "validation": ckpt["best"]}
    if a.get("averaged"):  # silk_train.py average: the steps whose networks were averaged
        training["averaged"] = a["averaged"]
    if a.get("stages"):  # fine-tuning stages (--init): where each began and its data plan
        training["stages"] = a["stages"]
    if a.get("dataset1_repeat", 1) > 1:
        training["dataset1_repeat"] = a["dataset1_repeat"]
    if a.get("mirror"):
        training["mirror"] = True
    if a.get("arm_turns", 0) > 0:
        training["arm_turns_degrees"] = a["arm_turns"]
    if a.get("long_gaps", 0) > 0:
        training["long_transition"] = {"share": a["long_gaps"], "range": list(LONG_TRANSITIONS)}
    config = export.model_config(cfg, a["preset"], a["mode"], ckpt["skeleton"], ckpt["stats"], training,
                                 output=a.get("output", "absolute"), reference_poses=ckpt.get("reference_poses"))
    export.save_model(out, model, config)
    if onnx:
        export.export_onnx(model, onnx)
    return model, config


def average_checkpoints(paths, out):
    """The mean of the networks of checkpoints of one run (the same preset and statistics);
    everything else is the last one's. Averaging the weights of the last checkpoints smooths
    the noise of the final steps, as an exponential moving average would."""
    ckpts = [torch.load(p, map_location="cpu", weights_only=False) for p in paths]
    last = ckpts[-1]
    for p, c in zip(paths, ckpts):
        same_stats = all(np.array_equal(c["stats"][k], last["stats"][k]) for k in last["stats"])
        if c["config"] != last["config"] or not same_stats:
            sys.exit(f"silk_train: {p} is another network or normalisation than {paths[-1]}; cannot average")
    last["model"] = {k: sum(c["model"][k].double() for c in ckpts).div(len(ckpts)).to(v.dtype)
                     for k, v in last["model"].items()}
    last["args"] = dict(last["args"], averaged=[c["step"] for c in ckpts])
    last["best"] = None  # the run's best validation was another network's
    save_checkpoint(out, **last)
    return last


def cmd_average(args):
    average_checkpoints(args.checkpoints, args.out)
    log(f"wrote {args.out}: the mean of {len(args.checkpoints)} checkpoints")


def cmd_export(args):
    if args.source.endswith(".safetensors"):
        model, config = export.load_model(args.source)
        if args.out and not args.data:
            sys.exit("silk_train: the source is a model file already; give --onnx, or --data to add reference poses")
        if args.data:  # the same network, with reference poses from the training files
            if not args.out or os.path.abspath(args.out) == os.path.abspath(args.source):
                sys.exit("silk_train: --data writes a new model file: give --out, another path than the source")
            core = import_core(args.core_path)
            train_files, _ = split_files(core, bvh_files(args.data), args.dataset)
            data = core.TrainingSet(train_files, window=window_frames(0.0), offset=config["training"].get("offset", 5),
                                    context=CONTEXT)
            config["retarget"] = export.retarget_config(reference_poses(data.statics, data.window_arms_turned))
            export.save_model(args.out, model, config)
            log(f"wrote {args.out}: {len(config['retarget']['reference_poses'])} reference poses from {len(train_files)} files")
    else:
        if not args.out:
            sys.exit("silk_train: export needs --out FILE.safetensors")
        model, _ = export_checkpoint(args.source, args.out)
        log(f"wrote {args.out}")
    if args.onnx:
        export.export_onnx(model, args.onnx)
        log(f"wrote {args.onnx}: inputs {export.check_onnx(args.onnx)[0]}")


# ---- eval -----------------------------------------------------------------------------------

def cmd_eval(args):
    core = import_core(args.core_path)
    model, config = export.load_model(args.model)
    train_files, test_files = benchmark_split(core, args.dataset, bvh_files(args.data), args.split)
    if not train_files or not test_files:
        sys.exit(f"silk_train: {args.data} needs train and {args.split} files")
    names = core.read_bvh(test_files[0]).names
    if list(names) != config["skeleton"]["joints"]:
        sys.exit(f"silk_train: {args.model} was trained on the skeleton {config['skeleton']['profile']}, "
                 f"whose joints differ from {os.path.basename(test_files[0])}'s")
    torch.set_num_threads(args.threads or os.cpu_count() or 1)
    log(f"benchmark: statistics from {len(train_files)} train files, {len(test_files)} {args.split} files")
    bench = core.Benchmark(train_files, test_files, protocol=args.dataset)
    stats = core.FeatureStats.from_dict({k: np.asarray(v) for k, v in config["normalisation"].items()})
    mode = config["features"]["velocity_mode"]
    outputs = {L: run_model(model, bench.model_inputs(L, mode, stats), "cpu") for L in bench.lengths}
    result = bench.evaluate({"silk": (stats, outputs, config["features"].get("output_mode", "absolute"))})
    print(result.json() if args.json else result.table())


def cmd_fixture(args):
    core = import_core(args.core_path)
    _, _, io = export.write_fixture(args.out, core, args.data)
    for name in ("tiny.safetensors", "tiny.onnx", "tiny_io.json"):
        p = os.path.join(args.out, name)
        log(f"wrote {p} ({os.path.getsize(p) / 1024:.0f} KiB)")


# ---- command line ---------------------------------------------------------------------------

def main(argv=None):
    p = argparse.ArgumentParser(prog="silk_train.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--core-path", help="folder holding the silk_core extension (default build/release/python)")
    sub = p.add_subparsers(dest="command", required=True)

    t = sub.add_parser("train", help="train a network")
    t.add_argument("--data", required=True, help="folder of .bvh files (searched recursively)")
    t.add_argument("--dataset", choices=["bandai", "lafan1"], default="bandai",
                   help="how the files split: Bandai Namco names, or LaFAN1 subjects (1-4 train)")
    t.add_argument("--out", required=True, help="run folder: checkpoints, CSV logs, model.safetensors")
    t.add_argument("--preset", choices=sorted(PRESETS), default="small")
    t.add_argument("--mode", choices=["causal", "paper"], default="causal", help="velocity mode")
    t.add_argument("--output", choices=["absolute", "interpolation-residual"], default="absolute",
                   help="what the network outputs for a missing frame: its features (the paper's) or their "
                        "difference to the gap's linear blend; a new stage (--init) may switch")
    t.add_argument("--steps", type=int, help="total optimiser steps (default: the preset's)")
    t.add_argument("--batch", type=int, default=64, help="global batch (split over processes)")
    t.add_argument("--offset", type=int, default=5, help="training window offset")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--warmup", type=int, help="Noam warm-up steps (default: the preset's)")
    t.add_argument("--base-lr", type=float, help="Noam base (default: the preset's)")
    t.add_argument("--weight-decay", type=float, default=0.0, help="AdamW weight decay")
    t.add_argument("--log-every", type=int, default=50)
    t.add_argument("--val-every", type=int, default=1000, help="0: no validation")
    t.add_argument("--checkpoint-every", type=int, default=500)
    t.add_argument("--snapshot-every", type=int, help="also keep RUN/step-N.pt every N steps (default 0: none; "
                   "--resume: the run's own)")
    t.add_argument("--resume", nargs="?", const="auto", help="continue from CKPT (default RUN/last.pt)")
    t.add_argument("--init", metavar="CKPT", help="a new stage: start from CKPT's network, optimiser and step "
                   "(fine-tuning with another data plan); --out is a new run folder")
    t.add_argument("--hold-out-styles", metavar="STYLE,...",
                   help="validate also on these dataset-1 styles of the train split, trained on none of their takes")
    t.add_argument("--mirror", action="store_true",
                   help="also train on every file's left/right mirror (the core's mirror_clip)")
    t.add_argument("--arm-turns", type=float, default=0.0, metavar="DEG",
                   help="also train on every file with each upper arm turned by a constant rotation of up to "
                        "DEG degrees about a random axis (arm poses the takes never hold); 0: off")
    t.add_argument("--unit-6d", type=float, default=0.0, metavar="W",
                   help="weight of the rotations' distance from orthonormal 6D (rotation_degeneracy); 0: off")
    t.add_argument("--long-gaps", type=float, default=0.0, metavar="SHARE",
                   help=f"draw L in {LONG_TRANSITIONS[0]}..{LONG_TRANSITIONS[1]} for this share of the batches "
                        f"(default 0: the paper's {TRANSITIONS[0]}..{TRANSITIONS[1]} only)")
    t.add_argument("--dataset1-repeat", type=int, default=1,
                   help="draw Bandai Namco dataset-1 windows (the styles) this many times per epoch")
    t.set_defaults(stages=[])
    t.add_argument("--max-files", type=int, help="use only the first N train (and validation) files")
    t.add_argument("--threads", type=int, help="torch threads per process (CPU)")
    t.add_argument("--device", choices=["auto", "cpu"], default="auto")

    e = sub.add_parser("export", help="checkpoint -> model file (+ ONNX), or model file -> ONNX")
    e.add_argument("source", help="a checkpoint (.pt) or a model file (.safetensors)")
    e.add_argument("--out", help="the .safetensors model file to write (from a checkpoint)")
    e.add_argument("--onnx", help="also write this ONNX file (opset 14, dynamic batch and sequence)")
    e.add_argument("--data", help="with a model file as the source: write it to --out with reference poses "
                                  "from this folder's training files")
    e.add_argument("--dataset", choices=["bandai", "lafan1"], default="bandai", help="how --data splits")

    v = sub.add_parser("eval", help="the benchmark table of `silk benchmark bandai` with the model's row")
    v.add_argument("--model", required=True)
    v.add_argument("--data", required=True)
    v.add_argument("--dataset", choices=["bandai", "lafan1"], default="bandai")
    v.add_argument("--split", choices=["test-takes", "test-styles"], default="test-takes",
                   help="Bandai Namco's test split (LaFAN1 has one: subject 5)")
    v.add_argument("--json", action="store_true")
    v.add_argument("--threads", type=int)

    m = sub.add_parser("average", help="the mean of several checkpoints' networks, as a checkpoint")
    m.add_argument("checkpoints", nargs="+", help="checkpoints of one run (the last gives everything else)")
    m.add_argument("--out", required=True, help="the checkpoint to write")

    f = sub.add_parser("fixture", help="write the C++ engine's parity fixture (tiny preset, random init)")
    f.add_argument("--out", default=os.path.join(ROOT, "models", "fixtures"))
    f.add_argument("--data", default=os.path.join(ROOT, "samples", "bandai"))

    args = p.parse_args(argv)
    if args.command == "train":
        train(args)
    elif args.command == "average":
        cmd_average(args)
    elif args.command == "export":
        cmd_export(args)
    elif args.command == "eval":
        cmd_eval(args)
    else:
        cmd_fixture(args)


if __name__ == "__main__":
    main()
