/* Preloaded by `make test-sanitize` in front of libasan: CasADi opens its plugins (the daqp
 * and IPOPT interfaces the RTI tests compare with) with RTLD_DEEPBIND, which AddressSanitizer
 * refuses; this dlopen drops that flag and hands over to the next dlopen (ASan's). Not part of
 * the compiled RTI. */
#define _GNU_SOURCE
#include <dlfcn.h>

void *dlopen(const char *file, int mode) {
  static void *(*next)(const char *, int);
  if (!next) *(void **)&next = dlsym(RTLD_NEXT, "dlopen");
  return next(file, mode & ~RTLD_DEEPBIND);
}
