/* One process-wide MuJoCo control callback that runs each rollout's own controller
   (controllers.robots.c_dispatch): a table, guarded by a mutex, from an MjData address
   to (step function, context). SLOTS is defined before this file by the Python side. */
#include <pthread.h>
#include <stddef.h>

#ifndef SLOTS
#error "SLOTS (controllers.robots.c_dispatch.DISPATCH_SLOTS) must be defined first"
#endif
typedef void (*step_fn)(void *);
static struct { const void *data; step_fn step; void *context; } slots[SLOTS];
static long high = 0;  /* slots[high..] are all free */
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;

int dispatch_register(const void *data, void *step, void *context) {
  int result = -1;
  pthread_mutex_lock(&lock);
  for (long i = 0; i < SLOTS; i++) {
    if (slots[i].data == NULL || slots[i].data == data) {
      slots[i].data = data; slots[i].step = (step_fn)step; slots[i].context = context;
      if (i >= high) high = i + 1;
      result = 0;
      break;
    }
  }
  pthread_mutex_unlock(&lock);
  return result;
}

void dispatch_unregister(const void *data) {
  pthread_mutex_lock(&lock);
  for (long i = 0; i < high; i++)
    if (slots[i].data == data) { slots[i].data = NULL; slots[i].step = NULL; }
  while (high > 0 && slots[high - 1].data == NULL) high--;
  pthread_mutex_unlock(&lock);
}

long dispatch_registered(void) {
  long count = 0;
  pthread_mutex_lock(&lock);
  for (long i = 0; i < high; i++) count += slots[i].data != NULL;
  pthread_mutex_unlock(&lock);
  return count;
}

void dispatch_callback(const void *model, void *data) {
  (void)model;
  step_fn step = NULL; void *context = NULL;
  pthread_mutex_lock(&lock);
  for (long i = 0; i < high; i++)
    if (slots[i].data == data) { step = slots[i].step; context = slots[i].context; break; }
  pthread_mutex_unlock(&lock);
  if (step != NULL) step(context);
}
