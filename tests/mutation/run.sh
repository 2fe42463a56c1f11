#!/usr/bin/env bash
# Mutation testing of one core physics module with cosmic-ray (not part of CI; see
# docs/testing.md). Each mutant runs only the tests of its module, in a private copy of the
# committed tree, so the checkout (shared with other engineers) never sees a mutant.
#
#   tests/mutation/run.sh MODULE [BUDGET_S [SAMPLE]]   e.g.  tests/mutation/run.sh _metrics 600
#
# SAMPLE > 0 keeps a uniform random sample of that many mutants (seed MUTATION_SEED, default 0)
# and drops the rest from the session: cosmic-ray makes 700-3300 mutants per core module and
# one costs 10-25 s here, so a whole module does not fit in a working day; a sample measures
# the kill rate with a binomial uncertainty (docs/testing.md).
#
# Needs cosmic-ray (pip install cosmic-ray, e.g. in a venv with --system-site-packages).
# Results: $WORK/report.txt (every mutant with its outcome) and the kill rate on stdout.
set -euo pipefail
MOD=${1:?module, e.g. _metrics}
BUDGET=${2:-900}
SAMPLE=${3:-0}
SEED=${MUTATION_SEED:-0}
CR=${COSMIC_RAY:-cosmic-ray}
REPO=$(git rev-parse --show-toplevel)
WORK=${MUTATION_WORKDIR:-/tmp/atlasjax-mutation}/$MOD

case "$MOD" in
  _metrics)    TESTS="tests/test_unequal_wheels.py" ;;
  _contact)    TESTS="tests/test_contact.py tests/test_resisting_torques.py tests/test_contact_batching.py" ;;
  _kinematics) TESTS="tests/test_kinematics.py tests/test_unequal_wheels.py tests/test_kinematics_conditions.py" ;;
  _dynamics)   TESTS="tests/test_motion_dynamics.py tests/test_resisting_torques.py tests/test_unequal_wheels.py tests/test_dynamics_references.py" ;;
  _wheel_shape) TESTS="tests/test_wheel_shape.py tests/test_unequal_wheels.py tests/test_profiles.py::test_every_evaluator_layout_matches_the_reference" ;;
  _montecarlo/model) TESTS="tests/test_tolerance_model.py tests/test_montecarlo.py" ;;
  _vibration)  TESTS="tests/test_vibration_inputs.py tests/test_coupled.py tests/test_rolling_inertia.py tests/test_reference_scipy.py tests/test_simulate.py::test_printed_and_kinematic_forcing_agree_for_smooth_profile tests/test_simulate.py::test_printed_eq_3_3_forcing_reproduces_notes_prototype" ;;
  _phi)        TESTS="tests/test_phi.py" ;;
  _simulate)   TESTS="tests/test_simulate.py tests/test_blocked_recurrence.py tests/test_run_limits.py tests/test_rolling_rate.py tests/test_reference_scipy.py" ;;
  *) echo "no test mapping for $MOD (edit tests/mutation/run.sh)" >&2; exit 2 ;;
esac

rm -rf "$WORK"
mkdir -p "$WORK"
git -C "$REPO" archive HEAD | tar -x -C "$WORK"
cat > "$WORK/cosmic-ray.toml" <<TOML
[cosmic-ray]
module-path = "atlasjax/$MOD.py"
timeout = 300.0
excluded-modules = []
# -x: stop at the first failure (a killed mutant needs one failing test)
# the persistent compilation cache serves every jitted function the mutant does not change
test-command = "env JAX_PLATFORMS=cpu OPENBLAS_NUM_THREADS=1 JAX_COMPILATION_CACHE_DIR=$WORK/../jax-cache JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=0 JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES=0 python -m pytest -x -q -p no:cacheprovider -n 0 $TESTS"

[cosmic-ray.distributor]
name = "local"
TOML
cd "$WORK"
python -c "import atlasjax, sys; sys.exit(0 if atlasjax.__file__.startswith('$WORK') else 1)" \
  || { echo "atlasjax is not imported from the copy" >&2; exit 1; }
"$CR" init cosmic-ray.toml session.sqlite
if [ "$SAMPLE" -gt 0 ]; then
  python - "$SAMPLE" "$SEED" <<'PY'
import random, sqlite3, sys
n, seed = int(sys.argv[1]), int(sys.argv[2])
db = sqlite3.connect("session.sqlite")
ids = sorted(r[0] for r in db.execute("select job_id from work_items"))
keep = set(random.Random(seed).sample(ids, min(n, len(ids))))
drop = [(i,) for i in ids if i not in keep]
db.executemany("delete from mutation_specs where job_id = ?", drop)
db.executemany("delete from work_items where job_id = ?", drop)
db.commit()
print(f"sampled {len(keep)} of {len(ids)} mutants (seed {seed})")
PY
fi
# one worker (the local distributor runs mutants one at a time), low priority, a time cap:
# mutants not reached stay pending and are reported as such
timeout "$BUDGET" nice -n 10 "$CR" exec cosmic-ray.toml session.sqlite || true
cr-report session.sqlite --show-pending > report.txt || true
tail -n 5 report.txt
cr-rate session.sqlite || true
