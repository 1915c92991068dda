# Sourced by the run scripts: one CPU per parallel run, so each run's agent and sims share a
# core (lockstep: no cross-core wake-up per step, see launcher/cpu_placement.h) and parallel
# runs never share one. slot_start JOBS CMD... runs CMD in the background in a free slot of
# JOBS, with that slot's CPU appended as its last argument.
mapfile -t slot_cpus < <(python3 -c 'import os; print(*sorted(os.sched_getaffinity(0)), sep="\n")')
slot_pids=()

slot_free() {  # echoes the index of a free slot among the first $1, or nothing
  local k
  for ((k = 0; k < $1; k++)); do
    if [ -z "${slot_pids[$k]:-}" ] || ! kill -0 "${slot_pids[$k]}" 2> /dev/null; then
      echo "$k"; return 0
    fi
  done
}

slot_start() {
  local jobs=$1 k cpu; shift
  while [ -z "$(slot_free "$jobs")" ]; do wait -n 2> /dev/null || true; done
  k=$(slot_free "$jobs")
  # The last CPUs first: CPU 0 takes more of the machine's interrupts.
  cpu=${slot_cpus[$(( ${#slot_cpus[@]} - 1 - k % ${#slot_cpus[@]} ))]}
  "$@" "$cpu" &
  slot_pids[$k]=$!
}
