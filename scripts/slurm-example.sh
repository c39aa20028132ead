#!/bin/bash
# Example Slurm batch script: 4 nodes x 8 ranks x 4 threads per rank.
#SBATCH --job-name=fdemtm
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=8
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --output=fdemtm-%j.log
set -euo pipefail
module load openmpi hdf5/parallel 2>/dev/null || true   # site-specific
export OMP_NUM_THREADS=$SLURM_CPUS_PER_TASK
# one rank per 4 cores, rayon uses the rank's cores
srun --cpu-bind=cores ./target/release/fdemtm --threads "$SLURM_CPUS_PER_TASK" run cases/my_case.toml
