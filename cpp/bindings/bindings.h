// One Bind<Area>(m) per C++ area, called in order by module.cc.
#pragma once

#include <pybind11/pybind11.h>

namespace mavcore::bindings {

void BindFeatures(pybind11::module_& m);
void BindMapping(pybind11::module_& m);
void BindPlanning(pybind11::module_& m);
void BindServo(pybind11::module_& m);
void BindSlam(pybind11::module_& m);
void BindRemote(pybind11::module_& m);

}  // namespace mavcore::bindings
