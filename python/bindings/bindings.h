// One bind function per C++ layer; module.cc calls them in dependency order.
#pragma once
#include <nanobind/nanobind.h>

namespace previo::py {
void bindGeometry(nanobind::module_& m);
void bindImu(nanobind::module_& m);
void bindGraph(nanobind::module_& m);
void bindInit(nanobind::module_& m);
void bindLiu(nanobind::module_& m);
void bindVision(nanobind::module_& m);
void bindImage(nanobind::module_& m);
}  // namespace previo::py
