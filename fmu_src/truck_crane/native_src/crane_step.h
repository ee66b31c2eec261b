/* Native communication step of the truck crane: declarations (see truck_crane/native.py). */
#ifndef CRANE_STEP_H
#define CRANE_STEP_H

#define CRANE_STEP_ABI 1

int crane_step_abi(void);

#endif
