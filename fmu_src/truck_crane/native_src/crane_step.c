/* Native communication step of the truck crane (mirror of model.py / simulator.py). */
#include "crane_step.h"

int crane_step_abi(void) { return CRANE_STEP_ABI; }
