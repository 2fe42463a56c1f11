"""The summary of a Monte Carlo run (summary.json): quantiles, failures, parameter
importance (Spearman and gradient sensitivities), timing."""

from __future__ import annotations

import math

import numpy as np

from . import model as mc
from .study import MonteCarloConfig, MonteCarloResult, fingerprint

QUANTILES = (1, 5, 25, 50, 75, 95, 99)
MAX_LISTED_FAILURES = 100


def _f(x):
    x = float(x)
    return x if math.isfinite(x) else None


def summarize(result: MonteCarloResult, config: MonteCarloConfig, sens, timing) -> dict:
    """The summary.json content: quantiles, failures, importance, timing."""
    ok = result.status == 0
    n = len(result.index)
    metrics = {}
    for j, name in enumerate(result.metric_names):
        v = result.metrics[ok, j]
        v = v[np.isfinite(v)]
        if len(v) == 0:
            metrics[name] = {"count": 0}
            continue
        q = np.percentile(v, QUANTILES)
        metrics[name] = {
            "count": int(len(v)),
            "mean": _f(np.mean(v)),
            "std": _f(np.std(v, ddof=1)) if len(v) > 1 else None,
            "min": _f(np.min(v)),
            "max": _f(np.max(v)),
            "quantiles": {f"{p}%": _f(x) for p, x in zip(QUANTILES, q)},
        }
    # failures: each names the drawn parameter furthest out (outside its domain, or the
    # largest |z|): what is known of the part, not a cause
    bad = np.nonzero(~ok)[0]
    model = config.model
    furthest = result.furthest
    if furthest is None:
        furthest = mc.furthest_parameters(model, result.values)[0]
    by_status = {}
    for code in np.unique(result.status[bad]):
        members_c = bad[result.status[bad] == code]
        names, counts = np.unique(
            [result.parameter_names[k] if k >= 0 else "none" for k in furthest[members_c]],
            return_counts=True,
        )
        order = np.argsort(-counts, kind="stable")
        by_status[str(int(code))] = {
            "count": int(len(members_c)),
            "message": mc.status_message(code),
            "furthest_parameters": {str(names[o]): int(counts[o]) for o in order},
        }
    reset = result.stable_when_reset or {}
    if reset:
        tally = {}
        for paths in reset.values():
            for p in paths or ["none"]:
                tally[p] = tally.get(p, 0) + 1
        by_status[str(mc.STATUS_SIM_UNSTABLE)]["stable_when_reset"] = dict(
            sorted(tally.items(), key=lambda kv: -kv[1])
        )

    def member(i):
        what = mc.describe_parameter(model, result.values[i], int(furthest[i]))
        msg = mc.status_message(result.status[i], result.sim_status[i])
        out = {
            "index": int(result.index[i]),
            "status": int(result.status[i]),
            "message": f"{msg}; {what['message']}",
            "sim_status": int(result.sim_status[i]),
            "kinematic_status": int(result.kinematic_status[i]),
            "furthest": what,
            "parameters": {
                p: _f(result.values[i, k]) for k, p in enumerate(result.parameter_names)
            },
        }
        paths = reset.get(int(result.index[i]))
        if paths is not None:
            out["stable_when_reset"] = paths
            out["message"] = (
                f"{msg}; "
                + (
                    f"stable again with {' or '.join(paths)} alone at its nominal"
                    if paths
                    else "no single parameter set back to its nominal makes it stable"
                )
                + f"; {what['message']}"
            )
        return out

    members = [member(i) for i in bad[:MAX_LISTED_FAILURES]]
    failures = {
        "count": int(len(bad)),
        "fraction": _f(len(bad) / n) if n else None,
        "by_status": by_status,
        "members": members,
        "listed": len(members),
    }
    # importance: Spearman on the standard variates (monotone in the parameter values),
    # gradient contributions G·std(u) from the nominal
    rho = mc.spearman(result.variates[ok], result.metrics[ok]) if result.variates.size else None
    importance, by_param, predicted = {}, {}, {}
    nominal = None
    if sens is not None:
        m0, st0, contrib = sens
        nominal = {
            "status": st0,
            "message": mc.status_message(st0),
            "metrics": {k: _f(v) for k, v in zip(result.metric_names, m0)},
        }
    spreads = config.model.spreads
    owner = []
    for s in spreads:
        owner += [s.path] * s.num_draws
    for j, name in enumerate(result.metric_names):
        rows = []
        for d, dname in enumerate(result.draw_names):
            row = {"parameter": dname}
            row["spearman"] = _f(rho[d, j]) if rho is not None and ok.sum() >= 3 else None
            if sens is not None:
                row["gradient_std"] = _f(sens[2][j, d])
            rows.append(row)

        def key(r):
            g = r.get("gradient_std")
            s = r.get("spearman")
            return -(abs(g) if g is not None else abs(s) if s is not None else 0.0)

        importance[name] = sorted(rows, key=key)
        agg = {}
        for s in spreads:
            ids = [d for d, o in enumerate(owner) if o == s.path]
            entry = {}
            if rho is not None and ids:
                r = [abs(rho[d, j]) for d in ids if np.isfinite(rho[d, j])]
                entry["max_abs_spearman"] = _f(max(r)) if r else None
            if sens is not None and ids:
                entry["gradient_std"] = _f(np.sqrt(np.sum(sens[2][j, ids] ** 2)))
            agg[s.path] = entry
        by_param[name] = agg
        if sens is not None:
            predicted[name] = _f(np.sqrt(np.sum(sens[2][j] ** 2)))
    return {
        "contacts": contacts(result, ok),
        "resolution": config.checks.get("roller_pass", {"status": 0, "message": "not simulated"}),
        "estimate": {k: v for k, v in config.checks.items() if k != "roller_pass"},
        "samples_requested": int(config.samples),
        "samples_completed": int(n),
        "complete": bool(result.complete),
        "seed": int(config.seed),
        "fingerprint": fingerprint(config),
        "metric_names": list(result.metric_names),
        "parameter_names": list(result.parameter_names),
        "parameters": {
            s.path: {
                "distribution": s.distribution,
                "scale": [float(x) for x in np.asarray(s.scale)],
                "shared": s.shared,
                "truncate": float(s.truncate) if s.distribution == "truncated_normal" else None,
                "unit": mc.PARAMETER_PATHS[s.path],
                "nominal": [
                    float(x) for x in np.asarray(mc.nominal_value(config.model.nominal, s.path))
                ],
                "domain": mc.PARAMETER_DOMAINS[s.path].text(),
                # the exact share of parts outside the domain (≤ MAX_IMPOSSIBLE_SHARE)
                "impossible_share": mc.impossible_share(
                    s, mc.nominal_value(config.model.nominal, s.path)
                )[0],
            }
            for s in spreads
        },
        "nominal": nominal,
        "metrics": metrics,
        "failures": failures,
        "importance": importance,
        "importance_by_parameter": by_param,
        "gradient_predicted_std": predicted if sens is not None else None,
        "timing": timing,
        "config": config.description,
    }


def contacts(result: MonteCarloResult, ok) -> dict:
    """Do the samples hold their contacts? In words, from the kinetic-slip margin
    μᵢNᵢ − |fᵢ| (negative: the sphere slips on a wheel) of the successful samples."""
    if "min_slip_margin_n" not in result.metric_names:
        return {"message": "not simulated: the slip margin is not known"}
    v = result.metric("min_slip_margin_n")[ok]
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return {"message": "no successful sample"}
    slipping = int(np.sum(v < 0))
    out = {"slipping": slipping, "samples": int(len(v)), "min_margin_n": _f(np.min(v))}
    if slipping == 0:
        out["message"] = (
            f"every sample holds its contacts (smallest kinetic-slip margin {np.min(v):.4g} N)"
        )
        return out
    need = result.metric("required_preload_n")[ok]
    need = need[np.isfinite(need)]
    q = float(np.percentile(need, 95)) if len(need) else math.nan
    out["message"] = (
        f"SLIP: {slipping} of {len(v)} samples ({slipping / len(v):.0%}) slip on their wheels "
        f"(kinetic-slip margin down to {np.min(v):.4g} N); their peak displacements are those of "
        f"a platform that loses traction. Carry the sphere on the wheels (gravity) or preload "
        f"it: 95 % of the samples need at most {q:.4g} N along the preload direction"
    )
    return out
