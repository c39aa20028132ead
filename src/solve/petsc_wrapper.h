/* The PETSc headers bindgen reads (build.rs). Linear solves only: KSP pulls in PC, Mat, Vec. */
#include <petscksp.h>
