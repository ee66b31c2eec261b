/* One lock for the whole process, shared by every copy of the shim (process_lock.c). */
#ifndef PROCESS_LOCK_H
#define PROCESS_LOCK_H

/* Taken around pythonfmu's fmi2Instantiate; not recursive. Returns what
 * process_unlock needs. */
int process_lock(void);
void process_unlock(int held);

#endif
