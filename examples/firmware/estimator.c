/* The header's functions alone, as out-of-line symbols: `make size` measures their code and
   constants (text), and tests/firmware checks this object needs no symbol from any library. */
#include "dc.h"

void size_estimate(const dc_real ranges[DC_ANCHORS], dc_real position[DC_DIMENSION]) {
  dc_estimate(ranges, position);
}

int size_estimate_available(const dc_real ranges[DC_ANCHORS], const unsigned char available[DC_ANCHORS],
                            dc_real position[DC_DIMENSION]) {
  return dc_estimate_available(ranges, available, position);
}

void size_command(const dc_real position[DC_DIMENSION], int agent, dc_real command[DC_DIMENSION]) {
  dc_command(position, agent, command);
}
