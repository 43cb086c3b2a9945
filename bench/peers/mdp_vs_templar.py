"""Train MDP's GrowingNeuralGasNode on an .npy observation file and print the same metrics as
crates/gng/examples/fit_npy.rs, as one JSON line.

    python mdp_vs_templar.py DATA.npy [--max-nodes 600] [--epochs 3] [--seed 1] ...
    python mdp_vs_templar.py --generate OUT.npy   # 30000 x 32 synthetic float32, fixed seed

Differences inherent to MDP 3.6 (not fixable by parameters): the winner's error grows by the
Euclidean (not squared) distance, and an inserted unit gets the mean of q's and f's errors.
Each epoch visits the data in a fresh shuffled order (seeded), as the Rust side does.
"""
import argparse
import json
import time

import numpy as np


def generate(path, n=30000, dim=32, clusters=12, seed=1):
    """Mixture of Gaussian blobs in [0, 1]^dim, clipped, like normalised range scans."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0.1, 0.9, size=(clusters, dim))
    labels = rng.integers(0, clusters, size=n)
    data = centres[labels] + rng.normal(0.0, 0.1, size=(n, dim))
    np.save(path, np.clip(data, 0.0, 1.0).astype("<f4"))


def metrics(nodes, edges, data):
    """QE (mean Euclidean), MSE, topographic error; chunked to bound memory."""
    qe = mse = bad = 0.0
    for start in range(0, len(data), 2048):
        x = data[start:start + 2048].astype(np.float64)
        d2 = ((x * x).sum(1)[:, None] - 2 * x @ nodes.T + (nodes * nodes).sum(1)[None, :])
        d2 = np.maximum(d2, 0.0)
        two = np.argsort(d2, axis=1)[:, :2]
        best = d2[np.arange(len(x)), two[:, 0]]
        qe += np.sqrt(best).sum()
        mse += best.sum()
        bad += sum((min(a, b), max(a, b)) not in edges for a, b in two)
    return qe / len(data), mse / len(data), bad / len(data)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("data", nargs="?")
    ap.add_argument("--generate")
    ap.add_argument("--max-nodes", type=int, default=600)
    ap.add_argument("--epochs", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--eps-b", type=float, default=0.05)
    ap.add_argument("--eps-n", type=float, default=0.0006)
    ap.add_argument("--lambda", dest="lam", type=int, default=100)
    ap.add_argument("--max-age", type=int, default=50)
    args = ap.parse_args()
    if args.generate:
        generate(args.generate)
        return
    import mdp

    data = np.load(args.data)
    if data.dtype != np.dtype("<f4") or data.ndim != 2:
        raise SystemExit(f"{args.data}: need a 2-D '<f4' array, got {data.dtype} {data.shape}")
    rng = np.random.default_rng(args.seed)
    start = data[rng.choice(len(data), size=2, replace=False)].astype(np.float64)
    node = mdp.nodes.GrowingNeuralGasNode(
        start_poss=[start[0], start[1]], eps_b=args.eps_b, eps_n=args.eps_n,
        max_age=args.max_age, lambda_=args.lam, alpha=0.5, d=0.995,
        max_nodes=args.max_nodes, dtype="float64")
    t0 = time.perf_counter()
    for _ in range(args.epochs):
        node.train(data[rng.permutation(len(data))].astype(np.float64))
    seconds = time.perf_counter() - t0
    g = node.graph
    index = {n: i for i, n in enumerate(g.nodes)}
    positions = np.array([n.data.pos for n in g.nodes])
    edges = {(min(index[e.head], index[e.tail]), max(index[e.head], index[e.tail]))
             for e in g.edges}
    qe, mse, te = metrics(positions, edges, data)
    print(json.dumps({
        "implementation": "mdp-" + mdp.__version__, "samples": len(data), "dim": data.shape[1],
        "epochs": args.epochs, "time_s": seconds,
        "samples_per_s": args.epochs * len(data) / seconds,
        "quantisation_error": qe, "mean_squared_error": mse, "topographic_error": te,
        "nodes": len(g.nodes), "edges": len(g.edges)}))


if __name__ == "__main__":
    main()
