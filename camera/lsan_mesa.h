/* LeakSanitizer suppressions for Mesa's own leaks (SANITIZE=1 builds):
 * OSMesa keeps allocations of OSMesaMakeCurrent and of llvmpipe (and LLVM
 * for its shaders) after OSMesaDestroyContext. Scoped to those libraries
 * only: every leak with a frame in our code, GLib, OpenCV or AprilTag is
 * still reported. Include once in each executable that renders (the hook
 * is an ordinary function LeakSanitizer looks up; without a sanitizer
 * nothing calls it). */
#pragma once

const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void) { return "leak:libOSMesa.so\nleak:libLLVM\n"; }
