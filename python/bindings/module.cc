#include "bindings.h"

NB_MODULE(_core, m) {
  m.doc() = "previo C++ core: SO(3), NavState, IMU preintegration";
  previo::py::bindGeometry(m);
  previo::py::bindImu(m);
  previo::py::bindGraph(m);
  previo::py::bindInit(m);
  previo::py::bindLiu(m);
  previo::py::bindVision(m);
  previo::py::bindImage(m);
}
