#!/usr/bin/env bash
# Mutation testing of one core physics module with cosmic-ray (not part of CI; see
# docs/testing.md). Each mutant runs only the tests of its module, in a private copy of the
# committed tree, so the checkout (shared with other engineers) never sees a mutant.
#
#   tests/mutation/run.sh MODULE [BUDGET_S]      e.g.  tests/mutation/run.sh _metrics 600
#
# Needs cosmic-ray (pip install cosmic-ray, e.g. in a venv with --system-site-packages).
# Results: $WORK/report.txt (every mutant with its outcome) and the kill rate on stdout.
set -euo pipefail
MOD=${1:?module, e.g. _metrics}
BUDGET=${2:-900}
CR=${COSMIC_RAY:-cosmic-ray}
REPO=$(git rev-parse --show-toplevel)
WORK=${MUTATION_WORKDIR:-/tmp/atlasjax-mutation}/$MOD

case "$MOD" in
  _metrics)    TESTS="tests/test_unequal_wheels.py" ;;
  _contact)    TESTS="tests/test_contact.py tests/test_resisting_torques.py" ;;
  _kinematics) TESTS="tests/test_kinematics.py tests/test_unequal_wheels.py" ;;
  _dynamics)   TESTS="tests/test_motion_dynamics.py tests/test_resisting_torques.py tests/test_unequal_wheels.py" ;;
  _wheel_shape) TESTS="tests/test_wheel_shape.py tests/test_unequal_wheels.py" ;;
  _montecarlo/model) TESTS="tests/test_tolerance_model.py tests/test_montecarlo.py" ;;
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
test-command = "env JAX_PLATFORMS=cpu OPENBLAS_NUM_THREADS=1 python -m pytest -x -q -p no:cacheprovider $TESTS"

[cosmic-ray.distributor]
name = "local"
TOML
cd "$WORK"
python -c "import atlasjax, sys; sys.exit(0 if atlasjax.__file__.startswith('$WORK') else 1)" \
  || { echo "atlasjax is not imported from the copy" >&2; exit 1; }
"$CR" init cosmic-ray.toml session.sqlite
# one worker (the local distributor runs mutants one at a time), low priority, a time cap:
# mutants not reached stay pending and are reported as such
timeout "$BUDGET" nice -n 10 "$CR" exec cosmic-ray.toml session.sqlite || true
cr-report session.sqlite --show-pending > report.txt || true
tail -n 5 report.txt
cr-rate session.sqlite || true
