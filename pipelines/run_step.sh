#!/usr/bin/env bash
# One experiment run of experiments.mk, here or as a Slurm job, with a progress line when it ends.
#   run_step.sh --target CURVE --label TEXT --progress DIR --session ID
#               [--executor local|slurm] [--slurm-log DIR] [--srun-args "ARGS"] -- COMMAND...
# The command's stderr goes to log.txt beside CURVE (under Slurm written by the job, so the
# folder must be on a filesystem the nodes share). A failed run prints its log, and under Slurm
# the last lines of srun's own log (SLURM_LOG_DIR/<job name>.log: job id, node, exit state),
# and exits with the run's status, as make expects.
set -uo pipefail
here=$(dirname "$0")
executor=local slurm_log='' srun_args=''
while [ $# -gt 0 ]; do
  case $1 in
    --target) target=$2; shift 2 ;;
    --label) label=$2; shift 2 ;;
    --progress) progress=$2; shift 2 ;;
    --session) session=$2; shift 2 ;;
    --executor) executor=$2; shift 2 ;;
    --slurm-log) slurm_log=$2; shift 2 ;;
    --srun-args) srun_args=$2; shift 2 ;;
    --) shift; break ;;
    *) echo "run_step: unknown option $1" >&2; exit 2 ;;
  esac
done
[ $# -gt 0 ] || { echo "run_step: no command after --" >&2; exit 2; }
run_dir=$(dirname "$target")
log=$run_dir/log.txt
mkdir -p "$run_dir"
progress() { python3 "$here/progress.py" "$1" --dir "$progress" --session "$session" --run "$target" "${@:2}"; }
progress start

case $executor in
  local)
    "$@" 2> "$log"
    status=$? ;;
  slurm)
    # One job of one task per run; srun's job name, so that squeue shows which run it is.
    name=onral_${label// /_}
    job_log=${slurm_log:-$run_dir}/$name.log
    mkdir -p "$(dirname "$job_log")"
    : > "$log"
    {
      echo "srun $srun_args ($(date -Iseconds))"
      # shellcheck disable=SC2086  # srun_args: several options, split on purpose
      srun --verbose --job-name="$name" --ntasks=1 --quit-on-interrupt --error="$(realpath "$log")" \
           $srun_args "$@" 2>&1 >&3
      status=$?
      echo "exit $status ($(date -Iseconds))"
    } 3>&1 > "$job_log" ;;
  *) echo "run_step: --executor $executor: expected local or slurm" >&2; exit 2 ;;
esac

progress finish --label "$label" --status "$status" --log "$log"
if [ "$status" != 0 ]; then
  cat "$log" >&2
  if [ "$executor" = slurm ]; then
    echo "slurm: $job_log:" >&2
    grep -E '^srun: (error:|jobid)|CANCELLED|^exit' "$job_log" | tail -n 5 >&2
  fi
fi
exit "$status"
