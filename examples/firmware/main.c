/* Runs the exported estimator and controller (dc.h, from `dcoupling export --prefix dc`) and
   prints through semihosting. With -DTEST_VECTORS="file.h" (tests/firmware writes one: the
   library's range vectors) it prints, per vector, the bits of dc_estimate, the code and bits
   of dc_estimate_available and the bits of dc_command, in hex: exact, and no floating-point
   formatting (which would pull double arithmetic into a float build); with TV_SAFETY_COUNT too,
   per safety vector "s", the code and the bits of dc_safety_filter's command. Without it, a demo. */
#include <string.h>
#include <unistd.h>

#include "dc.h"

static char out[4096];
static unsigned used;

static void flush(void) {
  if (used) write(1, out, used);
  used = 0;
}

static void put(const char* s) {
  while (*s) {
    if (used == sizeof out) flush();
    out[used++] = *s++;
  }
}

static void put_int(long value) {
  char text[24];
  int i = 23;
  int negative = value < 0;
  unsigned long u = negative ? 0ul - (unsigned long)value : (unsigned long)value;
  text[i] = 0;
  do {
    text[--i] = (char)('0' + u % 10);
    u /= 10;
  } while (u);
  if (negative) text[--i] = '-';
  put(text + i);
}

#ifdef TEST_VECTORS
#include TEST_VECTORS

static void put_hex(const dc_real* values, int count) {
  static const char digits[] = "0123456789abcdef";
  unsigned char bytes[sizeof(dc_real)];
  char text[2 * sizeof(dc_real) + 2];
  int v, b;
  for (v = 0; v < count; ++v) {
    memcpy(bytes, &values[v], sizeof bytes);
    for (b = 0; b < (int)sizeof bytes; ++b) { /* most significant byte first (little-endian core) */
      text[2 * b] = digits[bytes[sizeof bytes - 1 - b] >> 4];
      text[2 * b + 1] = digits[bytes[sizeof bytes - 1 - b] & 15];
    }
    text[2 * sizeof bytes] = ' ';
    text[2 * sizeof bytes + 1] = 0;
    put(text);
  }
}

int main(void) {
  dc_real x[DC_DIMENSION], heard[DC_DIMENSION], u[DC_DIMENSION];
  long v;
  int r, code;
  for (v = 0; v < TV_COUNT; ++v) {
    dc_estimate(tv_ranges[v], x);
    for (r = 0; r < DC_DIMENSION; ++r) heard[r] = (dc_real)-7; /* must survive a refusal */
    code = dc_estimate_available(tv_ranges[v], tv_available[v], heard);
    dc_command(x, tv_agent[v], u);
    put_hex(x, DC_DIMENSION);
    put_int(code);
    put(" ");
    put_hex(heard, DC_DIMENSION);
    put_hex(u, DC_DIMENSION);
    put("\n");
  }
#ifdef TV_SAFETY_COUNT
  /* The barrier filter (a scenario with safety:): per vector the code and the safe command. */
  for (v = 0; v < TV_SAFETY_COUNT; ++v) {
    for (r = 0; r < DC_DIMENSION; ++r) u[r] = tv_safety_nominal[v][r];
    code = TV_SAFETY_FILTER(v, u);
    put("s ");
    put_int(code);
    put(" ");
    put_hex(u, DC_DIMENSION);
    put("\n");
  }
#endif
  put("done ");
  put_int(v);
  put("\n");
  flush();
  return 0;
}

#else
/* Demo: ranges from a point near the anchors (square roots by Newton's method, no libm), the
   estimate from all anchors and with anchor 0 not heard, and agent 0's command, in mm. */
static dc_real root(dc_real s) {
  dc_real r = s > 1 ? s : 1;
  int i;
  for (i = 0; i < 40; ++i) r = (r + s / r) / 2;
  return r;
}

static void put_mm(const char* label, const dc_real* values) {
  int r;
  put(label);
  for (r = 0; r < DC_DIMENSION; ++r) {
    put(" ");
    put_int((long)(values[r] * 1000 + (values[r] < 0 ? -(dc_real)0.5 : (dc_real)0.5)));
  }
  put(" mm\n");
}

int main(void) {
  dc_real truth[DC_DIMENSION], ranges[DC_ANCHORS], x[DC_DIMENSION], u[DC_DIMENSION];
  unsigned char available[DC_ANCHORS];
  int i, r, code;
  for (r = 0; r < DC_DIMENSION; ++r) truth[r] = dc_centroid[r] + (dc_real)(r + 1) / 4;
  for (i = 0; i < DC_ANCHORS; ++i) {
    dc_real s = 0;
    for (r = 0; r < DC_DIMENSION; ++r) s += (truth[r] - dc_anchors[i][r]) * (truth[r] - dc_anchors[i][r]);
    ranges[i] = root(s);
    available[i] = i != 0;
  }
  put_mm("truth            ", truth);
  dc_estimate(ranges, x);
  put_mm("dc_estimate      ", x);
  dc_command(x, 0, u);
  put_mm("dc_command (mm/s)", u);
  code = dc_estimate_available(ranges, available, x);
  put("dc_estimate_available without anchor 0: code ");
  put_int(code);
  put("\n");
  if (code == 0) put_mm("  estimate       ", x);
  flush();
  return 0;
}
#endif
