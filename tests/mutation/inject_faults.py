"""Inject one physical fault at a time into a private copy of the committed tree, run the
test file that guards it there, record whether it failed (it must), restore the file.

    python tests/mutation/inject_faults.py [FAULT_ID ...]

The checkout is never modified (docs/testing.md). Not part of CI.
"""

import json
import os
import pathlib
import shutil
import subprocess
import sys
import time

SRC = pathlib.Path(__file__).resolve().parents[2]
WORK = pathlib.Path(os.environ.get("FAULT_WORKDIR", "/tmp/atlasjax-faults/tree"))
FAULTS = [
    # id, file, old, new, tests, -k
    (
        "placement-unit",
        "atlasjax/_montecarlo/model.py",
        "place[path] = jnp.radians(d)",
        "place[path] = d",
        "tests/test_tolerance_model.py",
        "",
    ),
    (
        "placement-nominal-deg",
        "atlasjax/_montecarlo/model.py",
        "        v = jnp.degrees(v)\n",
        "",
        "tests/test_tolerance_model.py",
        "",
    ),
    (
        "uniform-variate-std",
        "atlasjax/_montecarlo/model.py",
        "jnp.asarray(1.0 / math.sqrt(3.0), self.scale.dtype)",
        "jnp.asarray(1.0 / 3.0, self.scale.dtype)",
        "tests/test_tolerance_model.py",
        "",
    ),
    (
        "truncnorm-variate-std",
        "atlasjax/_montecarlo/model.py",
        "        return truncated_normal_std(self.truncate)",
        "        return jnp.ones((), self.scale.dtype)",
        "tests/test_tolerance_model.py",
        "",
    ),
    (
        "truncation-dropped",
        "atlasjax/_montecarlo/model.py",
        "v * jax.scipy.special.erf(c / math.sqrt(2))",
        "v",
        "tests/test_tolerance_model.py",
        "",
    ),
    (
        "relative-uses-mean-nominal",
        "atlasjax/_montecarlo/model.py",
        "scale = tol / 100.0 * np.abs(nom)",
        "scale = tol / 100.0 * np.mean(np.abs(nom))",
        "tests/test_tolerance_model.py",
        "",
    ),
    (
        "inertia-scale-factor",
        "atlasjax/_montecarlo/model.py",
        "p.sphere_inertia * (1.0 + d[0])",
        "p.sphere_inertia * (1.0 + 2.0 * d[0])",
        "tests/test_tolerance_model.py",
        "",
    ),
    (
        "lognormal-median-at-nominal",
        "atlasjax/_montecarlo/model.py",
        "jnp.expm1(sig * z - 0.5 * sig * sig) / r1",
        "jnp.expm1(sig * z) / r1",
        "tests/test_montecarlo_domain.py",
        "",
    ),
    (
        "lognormal-sigma-log1p-r",
        "atlasjax/_montecarlo/model.py",
        "        sig = jnp.sqrt(jnp.log1p(r1 * r1))\n",
        "        sig = jnp.log1p(r1)\n",
        "tests/test_montecarlo_domain.py",
        "",
    ),
    (
        "impossible-share-worst-coordinate",
        "atlasjax/_montecarlo/model.py",
        "part = float(-np.expm1(np.sum(np.log1p(-np.minimum(per, 1.0)))))",
        "part = float(np.max(per))",
        "tests/test_montecarlo_domain.py",
        "",
    ),
    (
        "impossible-share-untruncated",
        "atlasjax/_montecarlo/model.py",
        "return (_normal_cdf(np.clip(x, -c, c)) - lo) / (1.0 - 2.0 * lo)",
        "return _normal_cdf(x)",
        "tests/test_montecarlo_domain.py",
        "",
    ),
    (
        "impossible-share-one-side",
        "atlasjax/_montecarlo/model.py",
        "per = np.where(live, np.minimum(below + above, 1.0),",
        "per = np.where(live, np.minimum(below, 1.0),",
        "tests/test_montecarlo_domain.py",
        "",
    ),
    (
        "furthest-ignores-domain",
        "atlasjax/_montecarlo/model.py",
        "np.where(outside | ~any_out, np.abs(z), -1.0)",
        "np.abs(z)",
        "tests/test_montecarlo_domain.py",
        "",
    ),
    (
        "spin-sign-wrong-axis",
        "atlasjax/_dynamics.py",
        "smooth_sign(lay.contact_dirs @ Omega, eps)",
        "smooth_sign(Om_hat @ Omega, eps)",
        "tests/test_resisting_torques.py",
        "",
    ),
    (
        "rolling-sign-wrong-axis",
        "atlasjax/_dynamics.py",
        "smooth_sign(Om_hat @ Omega, eps))[:, None] * Om_hat",
        "smooth_sign(lay.contact_dirs @ Omega, eps))[:, None] * Om_hat",
        "tests/test_resisting_torques.py",
        "",
    ),
    (
        "resistance-assists",
        "atlasjax/_dynamics.py",
        "return -jnp.sum(roll + spin, axis=0)",
        "return jnp.sum(roll + spin, axis=0)",
        "tests/test_resisting_torques.py",
        "",
    ),
    (
        "spin-friction-dropped",
        "atlasjax/_dynamics.py",
        "spin = (params.friction * N * params.spin_lever",
        "spin = (N * params.spin_lever",
        "tests/test_resisting_torques.py",
        "",
    ),
    (
        "xi-max-radius",
        "atlasjax/_metrics.py",
        "r = jnp.mean(layout.wheel_radii)",
        "r = jnp.max(layout.wheel_radii)",
        "tests/test_unequal_wheels.py",
        "",
    ),
    (
        "xi-first-radius",
        "atlasjax/_metrics.py",
        "r = jnp.mean(layout.wheel_radii)",
        "r = layout.wheel_radii[0]",
        "tests/test_unequal_wheels.py",
        "",
    ),
    (
        "fk-mean-radius",
        "atlasjax/_kinematics.py",
        "b = layout.wheel_radii * jnp.asarray(wheel_speeds) / layout.sphere_radius",
        "b = jnp.mean(layout.wheel_radii) * jnp.asarray(wheel_speeds) / layout.sphere_radius",
        "tests/test_unequal_wheels.py",
        "",
    ),
    (
        "slip-ratio-mean-radius",
        "atlasjax/_kinematics.py",
        "    V = layout.wheel_radii * w\n",
        "    V = jnp.mean(layout.wheel_radii) * w\n",
        "tests/test_unequal_wheels.py",
        "",
    ),
    (
        "reflected-inertia-first-radius",
        "atlasjax/_dynamics.py",
        "refl = params.wheel_inertias / lay.wheel_radii**2",
        "refl = params.wheel_inertias / lay.wheel_radii[0] ** 2",
        "tests/test_unequal_wheels.py",
        "",
    ),
    (
        "friction-limit-no-sin",
        "atlasjax/_dynamics.py",
        "return smooth_abs(traction, s) / (params.friction * jnp.sin(params.layout.roller_angles))",
        "return smooth_abs(traction, s) / params.friction",
        "tests/test_unequal_wheels.py",
        "",
    ),
    (
        "required-preload-mean-for-max",
        "atlasjax/_simulate.py",
        "return jnp.maximum(jnp.max(need), 0.0)",
        "return jnp.maximum(jnp.mean(jnp.where(pos, need, 0.0)), 0.0)",
        "tests/test_unequal_wheels.py",
        "",
    ),
    (
        "gap-mean-roundness",
        "atlasjax/_wheel_shape.py",
        "    gap = shape.roundness * pitch  # θ_s, eq. 3.10",
        "    gap = jnp.mean(shape.roundness) * pitch  # θ_s, eq. 3.10",
        "tests/test_unequal_wheels.py",
        "",
    ),
]
only = sys.argv[1:]
shutil.rmtree(WORK, ignore_errors=True)
WORK.mkdir(parents=True)
subprocess.run(f"git -C {SRC} archive HEAD | tar -x -C {WORK}", shell=True, check=True)
results = {}
env = dict(os.environ, JAX_PLATFORMS="cpu", OPENBLAS_NUM_THREADS="1")
for fid, f, old, new, tests, k in FAULTS:
    if only and fid not in only:
        continue
    path = WORK / f
    orig = path.read_text()
    assert orig.count(old) == 1, (fid, orig.count(old))
    path.write_text(orig.replace(old, new))
    t0 = time.time()
    cmd = [
        "nice",
        "-n",
        "10",
        sys.executable,
        "-m",
        "pytest",
        "-x",
        "-q",
        "-p",
        "no:cacheprovider",
        tests,
    ]
    r = subprocess.run(cmd, cwd=WORK, env=env, capture_output=True, text=True)
    path.write_text(orig)
    tail = [
        l for l in r.stdout.splitlines() if l.startswith("FAILED") or "passed" in l or "failed" in l
    ]
    results[fid] = {
        "rc": r.returncode,
        # pytest-xdist ends a -x run at its first failure with rc 2 (interrupted), not 1
        "caught": r.returncode in (1, 2) and any(l.startswith("FAILED") for l in tail),
        "s": round(time.time() - t0),
        "tail": tail[-2:],
    }
    print(fid, results[fid], flush=True)
json.dump(results, open(WORK.parent / "results.json", "w"), indent=1)
