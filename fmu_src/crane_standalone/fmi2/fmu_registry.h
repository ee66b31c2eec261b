/* The live instances of this binary: a pointer a host passes is checked against them
 * before anything reads it (a garbage or freed fmi2Component is refused, not read). */
#ifndef CRANE_FMU_REGISTRY_H
#define CRANE_FMU_REGISTRY_H

int registry_add(const void *instance);     /* 1, or 0 when out of memory */
void registry_remove(const void *instance);
int registry_has(const void *instance);

#endif
