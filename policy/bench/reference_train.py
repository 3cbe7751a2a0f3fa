#!/usr/bin/python3
"""The reference side of `station bench --policy`: the policy network, loss and training step of
policy/src/{models,objectives} written again in Debian's python3-torch, timed on a synthetic batch
of the same shapes, threads and optimiser as the C++ trainer. It is a benchmark's yardstick only;
nothing in the product runs Python.

Mirrors, line for line:
  policy/src/models/model.{h,cc}        Mlp, ImageEncoder, InstructionEncoder, PolicyModel, augment
  policy/src/objectives/infonce.cc      symmetric_infonce, same_label_pairs
  policy/src/objectives/losses.cc       method_loss
  policy/src/bench/bench.cc             the synthetic batch and the timed step
Module and parameter names are the C++ ones ("phi.net.0.weight"), so that the C++ side can compare
them and load its weights here (--check).

Prints one JSON object on stdout. Without torch it prints {"unavailable": why} and exits 3.
"""

import argparse
import json
import math
import sys
import time

try:
    import torch
    import torch.nn as nn
    import torch.nn.functional as F
except ImportError as e:  # the benchmark reports it and goes on with its C++ side
    print(json.dumps({"unavailable": f"{sys.executable} cannot import torch: {e}"}))
    sys.exit(3)

PIXELS = "pixels"


def takes_language(method):
    return method != "gcbc"


def takes_goals(method):
    return method != "lcbc"


def aligned(method):
    return method in ("tra", "grif", "awr")


class Mlp(nn.Module):
    """Linear layers with layer norm and ReLU between them; no activation after the last."""

    def __init__(self, inputs, hidden, hidden_layers, out):
        super().__init__()
        layers, width = [], inputs
        for _ in range(hidden_layers):
            layers += [nn.Linear(width, hidden), nn.LayerNorm([hidden]), nn.ReLU()]
            width = hidden
        layers.append(nn.Linear(width, out))
        self.net = nn.Sequential(*layers)

    def forward(self, x):
        return self.net(x)


class ImageEncoder(nn.Module):
    """3 x 3 convolutions of stride 2 with ReLU, flattened: 8 channels while the side is over 64,
    then 16, 32, 32, 32."""

    def __init__(self, image_size):
        super().__init__()
        layers, channels, side = [], 3, image_size
        widths, s = [], image_size
        while s > 64:
            widths.append(8)
            s = (s + 1) // 2
        for out in widths + [16, 32, 32, 32]:
            layers += [nn.Conv2d(channels, out, 3, stride=2, padding=1), nn.ReLU()]
            channels, side = out, (side + 1) // 2
        layers.append(nn.Flatten())
        self.net = nn.Sequential(*layers)
        self.output_size = channels * side * side

    def forward(self, images):
        return self.net(images.contiguous(memory_format=torch.channels_last))


class InstructionEncoder(nn.Module):
    """Word vectors averaged over the instruction's words (0 pads), then an MLP."""

    def __init__(self, vocabulary, embedding, hidden, out):
        super().__init__()
        self.words = nn.Embedding(vocabulary, embedding, padding_idx=0)
        self.mlp = Mlp(embedding, hidden, 1, out)

    def forward(self, tokens):
        mask = tokens.ne(0).to(torch.float).unsqueeze(-1)
        mean = (self.words(tokens) * mask).sum(1) / mask.sum(1).clamp_min(1.0)
        return self.mlp(mean)


class Observations:
    def __init__(self, vector, images=None):
        self.vector, self.images = vector, images


class PolicyModel(nn.Module):
    def __init__(self, c, observation_size, vocabulary):
        super().__init__()
        self.c = c
        d, features = c["latent"], observation_size
        self.state_images = self.goal_images = None
        if c["mode"] == PIXELS:
            self.state_images = ImageEncoder(c["image_size"])
            if takes_goals(c["method"]):
                self.goal_images = ImageEncoder(c["image_size"])
            features += self.state_images.output_size
        state_code, z, head_layers = d, d, c["head_layers"]
        self.phi = self.psi = self.xi = None
        if aligned(c["method"]):
            self.phi = Mlp(features, c["hidden"], c["encoder_layers"], d)
            self.psi = Mlp(features, c["hidden"], c["encoder_layers"], d)
        else:
            state_code = features
            z = features if c["method"] == "gcbc" else d
            head_layers += c["encoder_layers"]
        if takes_language(c["method"]):
            self.xi = InstructionEncoder(vocabulary, c["word_embedding"], c["hidden"], d)
        self.head = Mlp(state_code + z, c["hidden"], head_layers, 7)
        initial = math.log(1.0 / c["temperature"])
        self.log_temporal_scale = nn.Parameter(torch.full((1,), initial))
        self.log_task_scale = nn.Parameter(torch.full((1,), initial))
        self.register_buffer("observation_mean", torch.zeros(observation_size))
        self.register_buffer("observation_std", torch.ones(observation_size))
        self.register_buffer("action_mean", torch.zeros(6))
        self.register_buffer("action_std", torch.ones(6))

    def normalise(self, observation):
        return ((observation - self.observation_mean) / self.observation_std).clamp(-5.0, 5.0)

    def observe(self, vectors, images=None):
        o = Observations(self.normalise(vectors))
        if self.state_images is not None:
            o.images = images.permute(0, 3, 1, 2).to(torch.float) / 255.0 - 0.5
        return o

    def normalise_action(self, action):
        motion = (action[:, 0:6] - self.action_mean) / self.action_std
        gripper = action[:, 6:7].gt(0.5).to(torch.float) * 2.0 - 1.0
        return torch.cat([motion, gripper], 1)

    @staticmethod
    def _features(o, images):
        return torch.cat([images(o.images), o.vector], 1) if images is not None else o.vector

    def encode_state(self, o):
        f = self._features(o, self.state_images)
        return self.phi(f) if self.phi is not None else f

    def encode_goal(self, o):
        f = self._features(o, self.goal_images)
        return self.psi(f) if self.psi is not None else f

    def encode_instruction(self, tokens):
        return self.xi(tokens)

    def act(self, state_code, z):
        return self.head(torch.cat([state_code, z], 1))

    def temporal_scale(self):
        return self.log_temporal_scale.clamp_max(math.log(100.0)).exp()

    def task_scale(self):
        return self.log_task_scale.clamp_max(math.log(100.0)).exp()


def augment(o, shift=4):
    """DrQ's shift and a colour jitter, as policy/src/models/model.cc's augment()."""
    if o.images is None:
        return o
    batch, side = o.images.size(0), o.images.size(2)
    padded = F.pad(o.images, (shift, shift, shift, shift), mode="replicate")
    at = torch.randint(0, 2 * shift + 1, (batch, 2), dtype=torch.long).tolist()
    shifted = [padded[i].narrow(1, at[i][0], side).narrow(2, at[i][1], side) for i in range(batch)]
    images = torch.stack(shifted)
    brightness = (torch.rand(batch, 1, 1, 1) - 0.5) * 0.2
    contrast = 0.8 + torch.rand(batch, 1, 1, 1) * 0.4
    mean = images.mean((1, 2, 3), keepdim=True)
    images = (images - mean) * contrast + mean + brightness
    return Observations(o.vector, images)


def same_label_pairs(labels):
    same = labels.unsqueeze(1).eq(labels.unsqueeze(0))
    return same.logical_and(torch.eye(labels.size(0), dtype=torch.bool).logical_not())


def symmetric_infonce(u, v, scale, exclude=None):
    """Returns (loss, row_loss, accuracy), as policy/src/objectives/infonce.cc."""
    logits = torch.matmul(F.normalize(u, dim=1), F.normalize(v, dim=1).t()) * scale
    if exclude is not None:
        logits = logits.masked_fill(exclude, -1e9)
    targets = torch.arange(u.size(0), dtype=torch.long)
    rows = F.cross_entropy(logits, targets, reduction="none")
    columns = F.cross_entropy(logits.t(), targets, reduction="none")
    accuracy = logits.argmax(1).eq(targets).to(torch.float).mean()
    return 0.5 * (rows.mean() + columns.mean()), rows, accuracy


def squared_error(predicted, target):
    return 0.5 * (predicted - target).pow(2).sum(1)


def method_loss(model, b):
    """The terms of policy/src/objectives/losses.cc's method_loss."""
    c, terms = model.c, {}
    state = model.encode_state(b["observations"])
    if c["method"] == "gcbc":
        terms["bc_goal"] = squared_error(model.act(state, model.encode_goal(b["futures"])), b["actions"]).mean()
        terms["total"] = terms["bc_goal"]
        return terms
    if c["method"] == "lcbc":
        language = model.encode_instruction(b["tokens"])
        terms["bc_language"] = squared_error(model.act(state, language), b["actions"]).mean()
        terms["total"] = terms["bc_language"]
        return terms
    language = model.encode_instruction(b["tokens"])
    goal = model.encode_goal(b["goals"])
    future = model.encode_goal(b["futures"])
    task_loss, _, _ = symmetric_infonce(goal, language, model.task_scale(), same_label_pairs(b["tasks"]))
    terms["nce_task"] = task_loss
    total = c["alpha_task"] * task_loss
    if c["method"] == "awr":
        with torch.no_grad():
            exclude = same_label_pairs(b["episodes"])
            _, now, _ = symmetric_infonce(state, goal, model.temporal_scale(), exclude)
            _, later, _ = symmetric_infonce(model.encode_state(b["next_observations"]), goal,
                                            model.temporal_scale(), exclude)
            weights = ((now - later) / c["awr_beta"]).exp().clamp_max(c["awr_max_weight"])
        terms["bc_language"] = (weights * squared_error(model.act(state, language), b["actions"])).mean()
        terms["bc_goal"] = (weights * squared_error(model.act(state, goal), b["actions"])).mean()
    else:
        terms["bc_language"] = squared_error(model.act(state, language), b["actions"]).mean()
        terms["bc_goal"] = squared_error(model.act(state, future), b["actions"]).mean()
    total = total + terms["bc_language"] + terms["bc_goal"]
    if c["method"] in ("tra", "awr"):
        temporal_loss, _, _ = symmetric_infonce(state, future, model.temporal_scale())
        terms["nce_temporal"] = temporal_loss
        total = total + c["alpha"] * temporal_loss
    terms["total"] = total
    return terms


SETS = ("observations", "next_observations", "futures", "goals")


def synthetic_batch(c, observation_size, vocabulary, length, tasks, seed):
    """The raw batch of bench.cc's synthetic_batch(), drawn by the same calls."""
    b = c["batch"]
    torch.manual_seed(seed)
    raw = {}
    for name in SETS:
        raw[name + "_vectors"] = torch.randn(b, observation_size)
        if c["mode"] == PIXELS:
            raw[name + "_images"] = torch.randint(0, 256, (b, c["image_size"], c["image_size"], 3),
                                                  dtype=torch.uint8)
    actions = torch.randn(b, 7) * 0.01
    actions.select(1, 6).copy_(torch.randint(0, 2, (b,)).to(torch.float))
    raw["actions"] = actions
    words = torch.arange(b, dtype=torch.long).remainder(length - 1) + 2
    raw["tokens"] = torch.randint(2, vocabulary, (b, length), dtype=torch.long).masked_fill(
        torch.arange(length, dtype=torch.long).unsqueeze(0) >= words.clamp_max(length).unsqueeze(1), 0)
    raw["episodes"] = torch.arange(b, dtype=torch.long).floor_divide(c["per_episode"])
    raw["tasks"] = raw["episodes"].remainder(tasks)
    return raw


def observed(model, raw, augmented):
    """What BatchTensors::of does: observe (and augment) the sets, the next observations only
    for awr, and normalise the actions."""
    b = {}
    for name in SETS:
        if name == "next_observations" and model.c["method"] != "awr":
            continue
        o = model.observe(raw[name + "_vectors"], raw.get(name + "_images"))
        b[name] = augment(o) if augmented else o
    b["actions"] = model.normalise_action(raw["actions"])
    b["tokens"], b["episodes"], b["tasks"] = raw["tokens"], raw["episodes"], raw["tasks"]
    return b


def loss_check(c, observation_size, vocabulary, path):
    """The loss of the C++ side's weights on its batch (bench.cc's write_loss_check)."""
    saved = torch.load(path)
    model = PolicyModel(c, observation_size, vocabulary)
    model.load_state_dict(dict(saved["parameters"]), strict=True)
    model.train()
    with torch.no_grad():
        terms = method_loss(model, observed(model, dict(saved["batch"]), augmented=False))
    return {name: value.item() for name, value in terms.items()}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", required=True, help="the TrainConfig as JSON (policy/config.h)")
    p.add_argument("--observation-size", type=int, required=True)
    p.add_argument("--vocabulary", type=int, required=True, help="token ids, reserved ones included")
    p.add_argument("--instruction-length", type=int, default=8)
    p.add_argument("--tasks", type=int, default=8)
    p.add_argument("--warmup", type=int, default=3)
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--check", help="a loss check file of the C++ side: report the loss of its weights here")
    a = p.parse_args()
    c = json.loads(a.config)
    torch.set_num_threads(c["threads"])
    out = {"torch": torch.__version__, "python": sys.version.split()[0], "threads": torch.get_num_threads()}
    if a.check:
        try:
            out["loss_check"] = loss_check(c, a.observation_size, a.vocabulary, a.check)
        except Exception as e:  # reported beside the timings, which do not depend on it
            out["loss_check"] = {"error": f"{type(e).__name__}: {e}"}

    raw = synthetic_batch(c, a.observation_size, a.vocabulary, a.instruction_length, a.tasks, a.seed)
    model = PolicyModel(c, a.observation_size, a.vocabulary)
    optimizer = torch.optim.Adam(model.parameters(), lr=c["learning_rate"])
    model.train()
    out["parameters"] = sum(t.numel() for t in model.parameters())
    out["parameter_shapes"] = {name: list(t.shape) for name, t in model.named_parameters()}
    augmented = c["mode"] == PIXELS
    step_ms = []
    for step in range(a.warmup + a.steps):
        start = time.perf_counter()
        terms = method_loss(model, observed(model, raw, augmented))
        optimizer.zero_grad()
        terms["total"].backward()
        optimizer.step()
        ms = 1e3 * (time.perf_counter() - start)
        if step == 0:
            out["first_loss"] = terms["total"].item()
        if step >= a.warmup:
            step_ms.append(ms)
    out["samples_per_s"] = 1e3 * c["batch"] * a.steps / sum(step_ms)
    out["step_ms"] = step_ms
    print(json.dumps(out))


if __name__ == "__main__":
    main()
