"""Tests of the silk_core extension: the trainer's only way to motion features.

Run with `/usr/bin/python3 -m pytest -p no:cacheprovider tests/python` (Debian's interpreter, the one the module is
built for). The module is taken from $SILK_PYTHON_BUILD, else build/release/python; the CLI it
is compared with lies next to that folder (<build>/silk).
"""
import glob
import json
import os
import pickle
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("SILK_PYTHON_BUILD", ROOT / "build" / "release" / "python")).resolve()
CLI = BUILD.parent / "silk"
sys.path.insert(0, str(BUILD))

import silk_core as sc  # noqa: E402

SAMPLES = ROOT / "samples" / "bandai"
MALFORMED = ROOT / "tests" / "data" / "malformed"
# The shared motion capture: $SILK_SHARED_DATA, else ../shared/data beside the checkout.
SHARED = Path(os.environ.get("SILK_SHARED_DATA") or ROOT.parent / "shared" / "data").resolve()
LAFAN = SHARED / "lafan1-excerpts" / "run1_subject5__frames0-1799.bvh"
WALK = SAMPLES / "dataset-2_walk_normal_001.bvh"
J = 22


def sample_split():
    files = sorted(str(p) for p in SAMPLES.glob("*.bvh"))
    train = [f for f in files if sc.bandai_split(f) == "train"]
    test = [f for f in files if sc.bandai_split(f) == "test-takes"]
    return train, test


@pytest.fixture(scope="module")
def training_set():
    return sc.TrainingSet(sample_split()[0], window=42, offset=5)


@pytest.fixture(scope="module")
def stats(training_set):
    return training_set.feature_stats("causal")


@pytest.fixture(scope="module")
def benchmark():
    train, test = sample_split()
    return sc.Benchmark(train, test, "bandai")


def unit_stats(joints=J):
    return sc.FeatureStats(np.zeros(sc.input_size(joints)), np.ones(sc.input_size(joints)),
                           np.zeros(sc.output_size(joints)), np.ones(sc.output_size(joints)))


# ---- reading clips --------------------------------------------------------------------------

def test_read_bvh_matches_the_cli_and_the_file():
    clip = sc.read_bvh(str(WALK))
    info = subprocess.run([str(CLI), "info", str(WALK)], check=True, capture_output=True, text=True).stdout
    field = lambda name: re.search(rf"^{name}\s+(.*)$", info, re.M).group(1)
    assert len(clip.names) == int(field("joints")) == J
    assert clip.frames == int(field("frames"))
    assert f"{clip.frame_time:.6f} s" in field("frame time")
    table = re.findall(r"^\s+(\d+)\s+(\S+)\s+(\S+)", info.split("channels", 1)[1], re.M)
    assert [name for _, name, _ in table] == clip.names
    assert [clip.names.index(p) if p != "-" else -1 for _, _, p in table] == clip.parents
    assert clip.profile.name == "bandai-namco" and clip.profile.known
    assert clip.names[clip.profile.hip] == "Hips"
    np.testing.assert_array_equal(clip.profile.forward, [0, 0, 1])  # "forward +Z"

    # The header's OFFSETs and, every Bandai joint having position channels first, the first
    # motion line's positions, as printed in the file.
    text = WALK.read_text()
    blocks = re.findall(r"(ROOT|JOINT|End Site).*\n\s*\{\s*OFFSET\s+(\S+)\s+(\S+)\s+(\S+)", text)
    offsets = [[float(v) for v in xyz] for kind, *xyz in blocks if kind != "End Site"]
    assert clip.offsets.shape == (J, 3)
    np.testing.assert_array_equal(clip.offsets, offsets)
    first = np.array(text.split("Frame Time:")[1].splitlines()[1].split(), float).reshape(J, 6)
    assert clip.positions.shape == (clip.frames, J, 3)
    np.testing.assert_array_equal(clip.positions[0], first[:, :3])
    assert clip.rotations.shape == (clip.frames, J, 4)
    np.testing.assert_allclose(np.linalg.norm(clip.rotations, axis=2), 1.0, atol=1e-12)


def test_rotations_are_wxyz_in_channel_order(tmp_path):
    # Zrotation 90 then Xrotation 90: Rz(90)·Rx(90), the quaternion (1/2, 1/2, 1/2, 1/2).
    bvh = tmp_path / "turn.bvh"
    bvh.write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
                   "Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\n"
                   "Frames: 2\nFrame Time: 0.5\n1 2 3 90 0 0\n1 2 3 90 90 0\n")
    clip = sc.read_bvh(str(bvh))
    s = np.sqrt(0.5)
    np.testing.assert_allclose(clip.rotations[0, 0], [s, 0, 0, s], atol=1e-12)
    np.testing.assert_allclose(clip.rotations[1, 0], [0.5, 0.5, 0.5, 0.5], atol=1e-12)
    np.testing.assert_array_equal(clip.positions[:, 0], [[1, 2, 3], [1, 2, 3]])
    assert clip.frame_time == 0.5


def malformed_rows():
    rows = re.findall(r"^\| `(\w+\.bvh)` \| (\d+) \| `(.*?)` \|", (MALFORMED / "README.md").read_text(), re.M)
    assert len(rows) == len(list(MALFORMED.glob("*.bvh")))
    return rows


@pytest.mark.parametrize("name,line,phrase", malformed_rows())
def test_malformed_files_raise_value_error_with_the_core_message(name, line, phrase):
    path = str(MALFORMED / name)
    with pytest.raises(ValueError) as error:
        sc.read_bvh(path)
    assert str(error.value).startswith(f"{path}:{line}: ")
    assert phrase in str(error.value)


def test_lafan1_profile_and_names():
    clip = sc.read_bvh(str(LAFAN))
    assert clip.profile.name == "lafan1" and clip.profile.hip == 0
    np.testing.assert_array_equal(clip.profile.forward, [0, 1, 0])
    assert "lafan1" in sc.builtin_profile_names()
    assert sc.lafan1_subject("walk1_subject5.bvh") == "subject5"
    assert sc.bandai_split("dataset-2_walk_normal_011.bvh") == "test-takes"
    assert sc.bandai_split("dataset-1_walk_angry_001.bvh") == "test-styles"
    assert sc.bandai_split("dataset-2_walk_normal_012.bvh") == "train"
    with pytest.raises(ValueError, match="dataset-N"):
        sc.bandai_split("my_clip.bvh")
    assert sc.window_starts(106, 65, 40) == [0, 40]
    assert (sc.input_size(J), sc.output_size(J), sc.static_size(J)) == (404, 202, 202)


# ---- training windows -----------------------------------------------------------------------

def test_training_set_windows_and_statics(training_set):
    ts = training_set
    expected = sum(len(sc.window_starts(sc.read_bvh(f).frames, 42, 5)) for f in ts.files)
    assert len(ts) == expected == ts.statics.shape[0]
    assert ts.statics.shape[1:] == (42, 202) and ts.statics.dtype == np.float32
    assert ts.joints == J and ts.names[1] == "Hips" and ts.parents[1] == 0 and ts.profile.hip == 1
    assert ts.window_file.shape == ts.window_start.shape == (len(ts),)
    np.testing.assert_array_equal(ts.window_start[:3], [0, 5, 10])
    # Relative to each window's frame 9: there, the root is at the origin facing +X.
    np.testing.assert_array_equal(ts.statics[:, 9, :4], np.tile([0, 0, 1, 0], (len(ts), 1)))
    # The hips' own root-space x and z are 0 (positions start at column 4, joint 1 at 7).
    np.testing.assert_allclose(ts.statics[:, :, 7], 0, atol=1e-4)
    np.testing.assert_allclose(ts.statics[:, :, 9], 0, atol=1e-4)
    assert 60 < ts.statics[:, :, 8].mean() < 110  # hip height in cm
    np.testing.assert_allclose(np.hypot(ts.statics[..., 2], ts.statics[..., 3]), 1, atol=1e-6)
    # float64 storage gives the same numbers, unrounded.
    double = sc.TrainingSet(ts.files, window=42, offset=5, dtype="float64")
    assert double.statics.dtype == np.float64
    np.testing.assert_allclose(double.statics, ts.statics, rtol=1e-6, atol=1e-4)


# Static rows (N, frames, 9J+4): the joints' root-space positions (N, frames, J, 3), their 6D
# rotations (N, frames, J, 3, 2) and those decoded to matrices by Gram-Schmidt (..., 3, 3).
def positions(statics):
    return statics[..., 4:4 + 3 * J].reshape(*statics.shape[:2], J, 3)


def rotations(statics):
    return statics[..., 4 + 3 * J:].reshape(*statics.shape[:2], J, 3, 2)


def matrices(six):
    a = six[..., 0] / np.linalg.norm(six[..., 0], axis=-1, keepdims=True)
    b = six[..., 1] - (a * six[..., 1]).sum(-1, keepdims=True) * a
    b /= np.linalg.norm(b, axis=-1, keepdims=True)
    return np.stack([a, b, np.cross(a, b)], axis=-1)


def test_a_mirrored_training_set_is_the_reflection_with_left_and_right_swapped(training_set):
    files = training_set.files
    plain = sc.TrainingSet(files, window=42, offset=5, dtype="float64")
    both = sc.TrainingSet(files, window=42, offset=5, dtype="float64", mirror=True)
    assert len(both) == 2 * len(plain) and both.window_mirrored.sum() == len(plain)
    np.testing.assert_array_equal(both.statics[~both.window_mirrored], plain.statics)
    own, mirror = plain.statics, both.statics[both.window_mirrored]
    names = plain.names
    swap = {"_L": "_R", "_R": "_L"}
    partner = [names.index(n[:-2] + swap[n[-2:]]) if n[-2:] in swap else names.index(n) for n in names]
    assert partner != list(range(J))
    # Root space: forward (x) and up (y) kept, the lateral z and the yaw's sine negated.
    np.testing.assert_allclose(mirror[..., :4], own[..., :4] * [1, -1, 1, -1], atol=1e-6)
    np.testing.assert_allclose(positions(mirror)[:, :, partner], positions(own) * [1, 1, -1], atol=0.1)  # cm
    # Rotations: R'_s(j) = M R_j Q_j with one Q_j per joint for every frame of every window.
    R, Rm = matrices(rotations(own)), matrices(rotations(mirror)[:, :, partner])
    Q = np.einsum("...ji,jk,...kl->...il", R, np.diag([1.0, 1.0, -1.0]), Rm)
    np.testing.assert_allclose(Q, np.broadcast_to(Q[:1, :1], Q.shape), atol=1e-4)
    np.testing.assert_allclose(np.abs(Q[0, 0]).sum(axis=-1), 1, atol=1e-6)  # Bandai Namco: axis permutations


def test_arms_turned_takes_turn_each_upper_arm_as_a_whole_by_one_rotation_per_file(training_set):
    files = training_set.files[:2]
    plain = sc.TrainingSet(files, window=42, offset=5, dtype="float64")
    both = sc.TrainingSet(files, window=42, offset=5, dtype="float64", arm_turns=40, seed=3)
    turned_mask = both.window_arms_turned
    assert len(both) == 2 * len(plain) and turned_mask.sum() == len(plain) and not both.window_mirrored.any()
    np.testing.assert_array_equal(both.statics[~turned_mask], plain.statics)
    own, turned = plain.statics, both.statics[turned_mask]
    file_of = both.window_file[turned_mask]
    R, Rt = matrices(rotations(own)), matrices(rotations(turned))
    names, parents = plain.names, plain.parents
    def ancestry(k):  # k and every joint above it
        while k >= 0:
            yield k
            k = parents[k]
    arms = set()
    turns = {}
    for side in "LR":
        upper = names.index(f"UpperArm_{side}")
        arm = [k for k in range(J) if upper in ancestry(k)]
        arms.update(arm)
        clavicle = parents[upper]
        # The turn in the clavicle's axes: T = Rc^T R'_j R_j^T Rc, the same for every joint of
        # the arm, every frame and every window of a file.
        Rc = R[:, :, clavicle]
        for j in arm:
            T = np.einsum("...ji,...jk,...lk,...lm->...im", Rc, Rt[:, :, j], R[:, :, j], Rc)
            for f in range(len(files)):
                Tf = T[file_of == f]
                np.testing.assert_allclose(Tf, np.broadcast_to(Tf[:1, :1], Tf.shape), atol=1e-6)
                turns.setdefault((side, f), Tf[0, 0])
        # Bones keep their lengths.
        forearm = names.index(f"LowerArm_{side}")
        length = lambda s: np.linalg.norm(positions(s)[:, :, forearm] - positions(s)[:, :, upper], axis=-1)
        np.testing.assert_allclose(length(turned), length(own), atol=1e-6)
    angles = {k: np.degrees(np.arccos(np.clip((np.trace(T) - 1) / 2, -1, 1))) for k, T in turns.items()}
    assert all(0 < a <= 40 + 1e-6 for a in angles.values()), angles
    assert len({round(a, 3) for a in angles.values()}) == 4, angles  # per side and per file
    assert np.abs(positions(turned)[:, :, sorted(arms)] - positions(own)[:, :, sorted(arms)]).max() > 1.0  # cm
    rest = [k for k in range(J) if k not in arms]
    np.testing.assert_allclose(turned[..., :4], own[..., :4], atol=1e-9)
    np.testing.assert_allclose(positions(turned)[:, :, rest], positions(own)[:, :, rest], atol=1e-9)
    np.testing.assert_allclose(rotations(turned)[:, :, rest], rotations(own)[:, :, rest], atol=1e-9)
    # The seed decides the turns.
    again = sc.TrainingSet(files, window=42, offset=5, dtype="float64", arm_turns=40, seed=3)
    other = sc.TrainingSet(files, window=42, offset=5, dtype="float64", arm_turns=40, seed=4)
    np.testing.assert_array_equal(again.statics, both.statics)
    assert np.abs(other.statics[turned_mask] - turned).max() > 1.0
    with pytest.raises(ValueError, match="arm_turns"):
        sc.TrainingSet(files, window=42, offset=5, arm_turns=-1)


def test_crops_are_rereferenced_to_their_own_last_context_frame(training_set):
    # A 50-frame window cropped at frame 5 is the 42-frame window that starts 5 frames later.
    files = training_set.files[:1]
    long = sc.TrainingSet(files, window=50, offset=5, dtype="float64")
    short = sc.TrainingSet(files, window=42, offset=5, dtype="float64")
    missing = 42 - 12
    crops = sc.model_targets(long.statics[:4], missing, unit_stats(), start=5)
    np.testing.assert_allclose(crops, short.statics[1:5, :41], atol=2e-4)  # float32 tokens
    per_window = sc.model_targets(long.statics[:2], missing, unit_stats(), start=[0, 5])
    np.testing.assert_allclose(per_window[0], short.statics[0, :41], atol=2e-4)
    np.testing.assert_allclose(per_window[1], short.statics[2, :41], atol=2e-4)
    with pytest.raises(ValueError, match="does not fit"):
        sc.model_targets(long.statics[:1], missing, unit_stats(), start=9)


def test_model_inputs_zero_at_missing_tokens(training_set, stats):
    batch = training_set.statics[:16]
    for missing in (5, 30):
        for mode in ("causal", "paper"):
            x = sc.model_inputs(batch, missing, mode, stats)
            assert x.shape == (16, 10 + missing + 1, 404) and x.dtype == np.float32
            assert np.all(x[:, 10:10 + missing] == 0)
            assert np.all(np.isfinite(x))
            assert np.all(np.abs(x[:, :10]).max(axis=2) > 0)
            assert np.all(np.abs(x[:, -1]).max(axis=1) > 0)
    # The modes differ only in the context frames' velocities (columns 4:8 and 206:404).
    paper = sc.model_inputs(batch, 15, "paper", stats)
    causal = sc.model_inputs(batch, 15, "causal", stats)
    statics_columns = np.r_[0:4, 8:206]
    np.testing.assert_array_equal(paper[..., statics_columns], causal[..., statics_columns])
    np.testing.assert_array_equal(paper[:, 10:], causal[:, 10:])
    assert not np.array_equal(paper[:, 1:10], causal[:, 1:10])
    y = sc.model_targets(batch, 15, stats)
    assert y.shape == (16, 26, 202) and np.all(np.isfinite(y))
    with pytest.raises(ValueError, match="velocity mode"):
        sc.model_inputs(batch, 15, "forward", stats)
    with pytest.raises(ValueError, match="statistics"):
        sc.model_inputs(batch, 15, "causal", unit_stats(joints=21))


def test_feature_stats_are_normalised_and_serialisable(training_set, stats):
    assert stats.input_mean.shape == stats.input_std.shape == (404,)
    assert stats.output_mean.shape == stats.output_std.shape == (202,)
    assert stats.input_std.min() >= sc.FeatureStats.min_std
    # The targets of every window are z-scores: mean ~0 and std ~1 where the feature moves.
    y = sc.model_targets(training_set.statics, 42 - 12, stats)
    moving = stats.output_std > 10 * sc.FeatureStats.min_std
    np.testing.assert_allclose(y.reshape(-1, 202).mean(axis=0)[moving], 0, atol=1e-3)
    np.testing.assert_allclose(y.reshape(-1, 202).std(axis=0)[moving], 1, atol=1e-3)
    # A subset by indices is the subset's statistics.
    part = sc.feature_stats(training_set.statics, "causal", indices=list(range(10)))
    np.testing.assert_allclose(part.input_mean, sc.feature_stats(training_set.statics[:10], "causal").input_mean)

    d = stats.to_dict()
    assert set(d) == {"input_mean", "input_std", "output_mean", "output_std"}
    assert all(v.dtype == np.float64 for v in d.values())
    back = sc.FeatureStats.from_dict(d)
    again = pickle.loads(pickle.dumps(stats))
    for key in d:
        np.testing.assert_array_equal(getattr(back, key), d[key])
        np.testing.assert_array_equal(getattr(again, key), d[key])
    with pytest.raises(ValueError, match="std"):
        sc.FeatureStats(d["input_mean"], np.zeros(404), d["output_mean"], d["output_std"])
    with pytest.raises(ValueError, match="one mean and one std"):
        sc.FeatureStats(d["input_mean"], d["input_std"][:-1], d["output_mean"], d["output_std"])


# ---- the benchmark --------------------------------------------------------------------------

def cli_json():
    out = subprocess.run([str(CLI), "benchmark", "bandai", "--data", str(SAMPLES), "--json"],
                         check=True, capture_output=True, text=True).stdout
    return out


def test_baselines_equal_the_cli(benchmark):
    text = cli_json()
    expected = json.loads(text)
    got = benchmark.baselines().to_dict()
    assert got["protocol"] == expected["protocol"] == "bandai"
    assert got["windows"] == expected["windows"] == benchmark.windows
    assert set(got["methods"]) == {"zerov", "interp"}
    for method, metrics in expected["methods"].items():
        for metric, by_length in metrics.items():
            for length, value in by_length.items():
                assert abs(got["methods"][method][metric][length] - value) <= 1e-9
    assert benchmark.baselines().json() + "\n" == text  # the very same text


def test_ground_truth_output_scores_zero(benchmark, stats):
    for L in (5, 30):
        truth = benchmark.model_targets(L, stats)
        assert truth.shape == (benchmark.windows, 10 + L + 1, 202)
        scores = benchmark.score(L, truth, stats)
        assert set(scores) == {"L2P", "L2Q", "NPSS", "RS", "POP"}
        assert all(scores[m] < 1e-3 for m in ("L2P", "L2Q", "NPSS", "POP")), scores
        assert scores["RS"] > 1  # the capture's own largest steps, degrees
        # A network that outputs the mean pose is far from it.
        assert benchmark.score(L, np.zeros_like(truth), stats)["L2P"] > 0.5


def test_interpolation_residual_targets_and_scores(benchmark, stats):
    for L in (5, 30):
        absolute = benchmark.model_targets(L, stats)
        residual = benchmark.model_targets(L, stats, output="interpolation-residual")
        # The keys' rows are the same; the gap's are the truth less the blend of frames 9 and 10 + L.
        assert np.array_equal(residual[:, :10], absolute[:, :10]) and np.array_equal(residual[:, -1], absolute[:, -1])
        w = (np.arange(1, L + 1) / (L + 1))[None, :, None]
        blend = absolute[:, 9:10] + w * (absolute[:, -1:] - absolute[:, 9:10])
        np.testing.assert_allclose(residual[:, 10:10 + L], absolute[:, 10:10 + L] - blend, atol=1e-4)
        scores = benchmark.score(L, residual, stats, "interpolation-residual")
        assert all(scores[m] < 1e-3 for m in ("L2P", "L2Q", "NPSS", "POP")), scores
        # Read as absolute rows, the residual is a wrong pose; a zero residual is the blend,
        # far nearer the truth than the mean pose that zero absolute rows give.
        assert benchmark.score(L, residual, stats)["L2P"] > 0.5
        zeros = np.zeros_like(residual)
        blend_l2p, mean_l2p = (benchmark.score(L, zeros, stats, m)["L2P"] for m in ("interpolation-residual", "absolute"))
        assert blend_l2p < (0.5 if L == 5 else 1.0) * mean_l2p
    result = benchmark.evaluate({"truth": (stats, {L: benchmark.model_targets(L, stats, "interpolation-residual")
                                                   for L in benchmark.lengths}, "interpolation-residual")})
    assert max(result.to_dict()["methods"]["truth"]["L2P"].values()) < 1e-3
    with pytest.raises(ValueError, match="unknown output mode 'delta'"):
        benchmark.model_targets(5, stats, output="delta")


def test_benchmark_inputs_match_the_training_inputs(benchmark, stats):
    for mode in ("causal", "paper"):
        x = benchmark.model_inputs(15, mode, stats)
        assert x.shape == (benchmark.windows, 26, 404) and x.dtype == np.float32
        assert np.all(x[:, 10:25] == 0) and np.all(np.isfinite(x))
    # The training path (TrainingSet statics -> model_inputs) on the test clips, with the test
    # windows' length and offset, gives the same tokens: features relative to frame 9 do not
    # see the benchmark's normalisation of the window.
    test_set = sc.TrainingSet(sample_split()[1], window=65, offset=40, dtype="float64")
    assert len(test_set) == benchmark.windows
    for mode in ("causal", "paper"):
        np.testing.assert_allclose(sc.model_inputs(test_set.statics, 15, mode, stats),
                                   benchmark.model_inputs(15, mode, stats), atol=1e-4)


def test_evaluate_gives_the_cli_table_with_a_model(benchmark, stats):
    outputs = {L: benchmark.model_targets(L, stats) for L in benchmark.lengths}
    result = benchmark.evaluate({"truth": (stats, outputs)})
    table = result.table()
    assert table.startswith(f"bandai benchmark, {benchmark.windows} test windows")
    assert re.search(r"^truth\s+0\.0000 \(0\.00x\)", table, re.M)
    d = result.to_dict()
    assert list(d["methods"]) == ["interp", "truth", "zerov"]  # JSON objects are sorted by name
    assert d["methods"]["interp"] == benchmark.baselines().to_dict()["methods"]["interp"]
    truth = d["methods"]["truth"]
    assert max(max(truth[m].values()) for m in ("L2P", "L2Q", "NPSS", "bone_length_error")) < 1e-3
    # The reconstructed ground truth skates as the recorded one does (FS is not an error).
    for L, fs in d["ground_truth"]["FS"].items():
        assert abs(truth["FS"][L] - fs) <= 1e-3 * (1 + fs)
    with pytest.raises(ValueError, match="no outputs for L = 15"):
        benchmark.evaluate({"partial": (stats, {5: outputs[5]})})
    with pytest.raises(ValueError, match="must have the shape"):
        benchmark.score(5, outputs[15], stats)
