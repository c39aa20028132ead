#!/bin/bash
# Example Slurm batch script: 4 nodes x 8 ranks x 4 threads per rank, restartable.
# Five minutes before the time limit Slurm sends USR1 to this script (B:), which forwards it
# to the ranks; fdemtm finishes its step, writes a checkpoint and its outputs so far, and
# exits with status 75. Submitting the same script again continues from the newest
# checkpoint (any rank count), until the run ends with status 0.
#SBATCH --job-name=fdemtm
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=8
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --signal=B:USR1@300
#SBATCH --output=fdemtm-%j.log
set -uo pipefail
module load openmpi hdf5/parallel 2>/dev/null || true   # site-specific
# not scripts/env.sh: its laptop/CI settings (TCP only, no single-copy, oversubscription)
# would keep OpenMPI off the cluster's fast network
CASE=cases/my_case.toml
OUT=out                          # the case's output.directory
PREFIX=my_case                   # its output.prefix (default: the case name)
# fdemtm's threads are rayon's (OMP_NUM_THREADS does nothing for them); --threads below
# sets them too
export RAYON_NUM_THREADS=$SLURM_CPUS_PER_TASK
# since Slurm 22.05 srun does not inherit --cpus-per-task: pass it on, or every rank's rayon
# threads share one core
export SRUN_CPUS_PER_TASK=$SLURM_CPUS_PER_TASK
RESTART=()
for ck in "$OUT/$PREFIX.checkpoint.h5" "$OUT/$PREFIX.checkpoint.prev.h5"; do
    if [ -f "$ck" ]; then RESTART=(--restart "$ck"); break; fi
done
srun --cpu-bind=cores ./target/release/fdemtm --threads "$SLURM_CPUS_PER_TASK" \
    run "$CASE" --output-dir "$OUT" "${RESTART[@]}" &
pid=$!
trap 'kill -USR1 $pid' USR1
wait $pid; status=$?
# a trapped signal interrupts the first wait: wait for the run to finish its checkpoint
while kill -0 $pid 2>/dev/null; do wait $pid; status=$?; done
if [ $status -eq 75 ]; then
    echo "fdemtm stopped at its checkpoint; resubmit this script to continue"
    # sbatch "$0"   # (uncomment to resubmit automatically)
fi
exit $status
