#!/usr/bin/env bash
# End-to-end tests of the fluctus driver: exit codes, error messages, outputs,
# restart. Usage: test_driver.sh FLUCTUS_BINARY SOURCE_DIR WORK_DIR [MPIEXEC]
set -uo pipefail
fluctus=$1 src=$2 work=$3 mpiexec=${4:-}
source "$src/tests/driver/driver_support.sh"

cat > good.toml <<'TOML'
[run]
name = "probe"
steps = 20
dt = 0.5
seed = 11
[grid]
cells = [8, 8, 4]
length = [8.0, 8.0, 4.0]
[output]
dir = "out"
every = 10
checkpoint_every = 10
keep_checkpoints = 1
diagnostics_every = 5
[log]
progress_every = 10
[noise_probe]
passes = 1
TOML

expect 0 "fluctus 0." "$fluctus" --version
expect 0 "usage:" "$fluctus" --help
expect 2 "no command given" "$fluctus"
expect 2 "unknown command 'frobnicate'" "$fluctus" frobnicate
expect 2 "run needs a DECK" "$fluctus" run
expect 2 "unknown option '--bogus'" "$fluctus" run good.toml --bogus
expect 2 "missing.toml: cannot open deck file" "$fluctus" check missing.toml
expect 0 "| \`grid.cells\` |" "$fluctus" keys

# check: validates, prints the resolved deck with defaults, runs nothing.
expect 0 "keep_checkpoints = 1" "$fluctus" check good.toml
grep -q 'level = "info"' out.txt && pass || fail "check does not print defaults"
[[ ! -d out ]] && pass || fail "check wrote output"

# Bad decks: exit 2 with file, line and key.
printf '[run]\nsteps = 10\ndt = 0.1\n[grid]\ncells = [8, 8, 0]\nlength = [1.0, 1.0, 1.0]\n[noise_probe]\n' > bad1.toml
expect 2 "bad1.toml:5:" "$fluctus" check bad1.toml
grep -q "grid.cells" err.txt && pass || fail "bad1: key not named: $(cat err.txt)"
printf '[run]\nstep = 10\ndt = 0.1\n[grid]\ncells = [8, 8, 1]\nlength = [1.0, 1.0, 1.0]\n[noise_probe]\n' > bad2.toml
expect 2 "bad2.toml:2:" "$fluctus" run bad2.toml
grep -q "did you mean 'run.steps'" err.txt && pass || fail "bad2: no suggestion: $(cat err.txt)"
expect 2 "grid.cells" "$fluctus" check good.toml --set grid.cells=[8,8]
expect 2 "run.seed" "$fluctus" check good.toml --set run.seed=-3
printf '[run]\nsteps = 10\ndt = 0.1\n[grid]\ncells = [8, 8, 1]\nlength = [1.0, 1.0, 1.0]\n' > nocomp.toml
expect 2 "names no component" "$fluctus" check nocomp.toml

# A real run: exit 0, progress lines, the timing table, files under final names only.
expect 0 "progress step=10 " "$fluctus" run good.toml
grep -q "^phase " out.txt && pass || fail "no timing table"
for f in out/probe_00000000.h5 out/probe_00000010.h5 out/probe_00000020.h5 out/probe_00000020.xmf \
         out/probe_diagnostics.h5 out/checkpoint_00000020.h5; do
  [[ -f $f ]] && pass || fail "missing $f"
done
[[ ! -f out/checkpoint_00000010.h5 ]] && pass || fail "keep_checkpoints = 1 kept an old checkpoint"
ls out | grep -q '\.part$' && fail "partial files left: $(ls out)" || pass

# Restart from the step-10 checkpoint of a second run gives the same final field file.
expect 0 "" "$fluctus" run good.toml --set output.dir=\"out2\" --set output.keep_checkpoints=5
expect 0 "" "$fluctus" run good.toml --set output.dir=\"out3\" --set run.steps=10
expect 0 "" "$fluctus" run good.toml --set output.dir=\"out3\" --restart out3/checkpoint_00000010.h5
if command -v h5dump >/dev/null; then
  h5dump -d /data/20/meshes/noise out2/probe_00000020.h5 > a.txt 2>&1
  h5dump -d /data/20/meshes/noise out3/probe_00000020.h5 > b.txt 2>&1
  cmp -s <(sed 1d a.txt) <(sed 1d b.txt) && pass || fail "restarted run differs"
fi
expect 2 "" "$fluctus" run good.toml --restart does_not_exist.h5 --set output.dir=\"out4\"

# Under MPI: the same deck on 2 ranks.
if [[ -n $mpiexec ]]; then
  expect 0 "progress step=20 " "$mpiexec" -n 2 "$fluctus" run good.toml --set output.dir=\"outmpi\"
  expect 2 "bad1.toml:5:" "$mpiexec" -n 2 "$fluctus" check bad1.toml
  # Bad decks are reported once, by rank 0.
  [[ $(grep -c "bad1.toml:5:" err.txt) -eq 1 ]] && pass || fail "error printed $(grep -c bad1 err.txt) times"
fi

echo "$passes passed, $failures failed"
[[ $failures -eq 0 ]]
