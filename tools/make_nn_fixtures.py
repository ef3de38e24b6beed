"""Golden values for regulus's optimizer and policy heads from PyTorch:

* ``rmsprop.json``: ``torch.optim.RMSprop`` (not centered, no momentum) over 25 steps of
  seeded random gradients, with PyTorch's defaults and with A2C's settings of
  Stable-Baselines3 (``alpha = 0.99, eps = 1e-5, lr = 7e-4``);
* ``categorical.json``: ``torch.distributions.Categorical(logits=z)``'s log-probabilities and
  entropies of seeded rows (some with large and some with equal logits), and the gradient of
  ``sum(g * log_prob(a) + h * entropy())`` with respect to ``z``, by autograd.

Run from the repository root with a Python that has torch (the CI venv does):
``python tools/make_nn_fixtures.py``; it writes tests/fixtures/nn/.
"""
import sys

import torch

from fixture_files import dump

SEED = 20261217


def rmsprop_cases():
    gen = torch.Generator().manual_seed(SEED)
    cases = []
    for name, settings in [("torch_defaults", {}), ("sb3_a2c", {"lr": 7e-4, "alpha": 0.99, "eps": 1e-5})]:
        params = torch.randn(37, generator=gen, dtype=torch.float32)
        start = params.clone()
        grads = [torch.randn(37, generator=gen, dtype=torch.float32) * 0.1 for _ in range(25)]
        p = torch.nn.Parameter(params.clone())
        opt = torch.optim.RMSprop([p], **settings)
        for g in grads:
            opt.zero_grad()
            p.grad = g.clone()
            opt.step()
        group = opt.param_groups[0]
        cases.append({
            "name": name,
            "lr": group["lr"],
            "alpha": group["alpha"],
            "eps": group["eps"],
            "start": start.tolist(),
            "grads": [g.tolist() for g in grads],
            "params": p.detach().tolist(),
            "square_avg": opt.state[p]["square_avg"].tolist(),
        })
    return cases


def categorical_cases():
    gen = torch.Generator().manual_seed(SEED + 1)
    cases = []
    for n, batch, scale in [(2, 5, 1.0), (4, 6, 3.0), (9, 4, 30.0)]:
        z = (torch.randn(batch, n, generator=gen, dtype=torch.float64) * scale).to(torch.float32)
        z[0] = 0.0  # a row of equal logits
        z = z.requires_grad_()
        actions = torch.randint(0, n, (batch,), generator=gen)
        g = torch.randn(batch, generator=gen, dtype=torch.float32)
        h = torch.randn(batch, generator=gen, dtype=torch.float32)
        dist = torch.distributions.Categorical(logits=z)
        log_prob, entropy = dist.log_prob(actions), dist.entropy()
        (g * log_prob + h * entropy).sum().backward()
        cases.append({
            "n": n,
            "logits": z.detach().flatten().tolist(),
            "actions": actions.tolist(),
            "grad_log_prob": g.tolist(),
            "grad_entropy": h.tolist(),
            "log_probs": torch.log_softmax(z.detach(), dim=-1).flatten().tolist(),
            "log_prob": log_prob.detach().tolist(),
            "entropy": entropy.detach().tolist(),
            "grad_logits": z.grad.flatten().tolist(),
        })
    return cases


def main():
    torch.set_num_threads(1)
    meta = {"generator": "tools/make_nn_fixtures.py", "torch": torch.__version__, "seed": SEED}
    dump("nn", "rmsprop.json", {"meta": meta, "cases": rmsprop_cases()})
    dump("nn", "categorical.json", {"meta": meta, "cases": categorical_cases()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
