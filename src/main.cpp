#include <petscsys.h>
int main(int argc, char **argv) {
  PetscCall(PetscInitialize(&argc, &argv, nullptr, "fluidbed"));
  PetscCall(PetscFinalize());
  return 0;
}
