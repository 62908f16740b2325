#!/usr/bin/env python3
"""Summarises the finished runs OUT/<configuration>/seed<k>/ of ENV as normalized scores
(expert = the demonstrations' return, random = results/cache/random_returns.json):
OUT/summary.csv (one row per run) and OUT/summary.md (the mean per configuration with a 95%
percentile-bootstrap interval, best first). Usage: summarize_runs.py ENV OUT TITLE"""
import csv, json, pathlib, random as rnd, statistics, sys
env_id, out, title = sys.argv[1], pathlib.Path(sys.argv[2]), sys.argv[3]
randoms = json.load(open("results/cache/random_returns.json"))
random = next(v["mean_return"] for v in randoms.values() if v["env"] == env_id)
rows = []
for p in sorted(out.glob("*/seed*/policy.json")):
    m = json.loads(p.read_text())
    score = (m["eval_return"] - random) / (m["expert_return"] - random)
    rows.append(dict(config=p.parent.parent.name, seed=m["seed"], env_steps=m["env_steps"],
                     eval_return=m["eval_return"], normalized=score,
                     wall_seconds=m["wall_seconds"]))
with open(out / "summary.csv", "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else ["config"])
    w.writeheader()
    w.writerows(rows)
def ci95(xs, resamples=10_000):
    """Percentile-bootstrap 95% interval of the mean (numpy's linear percentile rule)."""
    if len(xs) < 2:
        return (xs[0], xs[0])
    g = rnd.Random(0)
    ms = sorted(statistics.mean(g.choices(xs, k=len(xs))) for _ in range(resamples))
    def pct(q):
        pos = q * (len(ms) - 1)
        lo = int(pos)
        hi = min(lo + 1, len(ms) - 1)
        return ms[lo] + (ms[hi] - ms[lo]) * (pos - lo)
    return (pct(0.025), pct(0.975))
by = {}
for r in rows:
    by.setdefault(r["config"], []).append(r)
lines = [f"# {title} (random {random:.2f})", "",
         "| configuration | seeds | mean normalized | 95% CI | per seed | mean return | env steps/s |",
         "|---|---|---|---|---|---|---|"]
for name, rs in sorted(by.items(), key=lambda kv: -statistics.mean(r["normalized"] for r in kv[1])):
    per = ", ".join(f"{r['normalized']:.3f}" for r in sorted(rs, key=lambda r: r["seed"]))
    sps = statistics.mean(r["env_steps"] / r["wall_seconds"] for r in rs)
    lo, hi = ci95([r["normalized"] for r in rs])
    lines.append(f"| `{name}` | {','.join(str(r['seed']) for r in rs)} | "
                 f"{statistics.mean(r['normalized'] for r in rs):.3f} | [{lo:.3f}, {hi:.3f}] | {per} | "
                 f"{statistics.mean(r['eval_return'] for r in rs):.1f} | {sps:,.0f} |")
(out / "summary.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
