# Laptop and CI settings, sourced by the scripts (test, run-main, fuzz): OpenMPI settings so
# that runs work as root (containers, CI) and with more ranks than cores (the 2- and 3-rank
# tests on a 2-core machine). Not for clusters: the transports forced below keep OpenMPI off
# InfiniBand/Omni-Path; see scripts/slurm-example.sh and the README's cluster section.
export OMPI_ALLOW_RUN_AS_ROOT=1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1
# quiet OpenMPI's warnings about missing high-speed networks on laptops and CI
export OMPI_MCA_btl="self,vader,tcp"
export OMPI_MCA_btl_vader_single_copy_mechanism=none
# one BLAS thread per rank where a threaded OpenBLAS serves libblas.so.3 (scripts/setup installs
# the serial one): the ranks and rayon's threads already fill the cores
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
# the build targets x86-64-v3 (AVX2, .cargo/config.toml); on an x86-64 CPU without AVX2 build
# for the baseline instead (the same results: the target only widens the force kernels' lanes)
if [ -z "${RUSTFLAGS+x}" ] && [ "$(uname -m)" = x86_64 ] && ! grep -qw avx2 /proc/cpuinfo 2>/dev/null; then
    echo "env.sh: this CPU has no AVX2: building for baseline x86-64 (RUSTFLAGS=\"\")" >&2
    export RUSTFLAGS=""
fi
