// A Python progress callable as a core ProgressFn (core/progress.hpp): called
// with the GIL reacquired; None or a true value continues, False stops.
#pragma once

#include "common.hpp"
#include "myoscale/core/progress.hpp"

namespace myoscale::bindings {

/// nullptr for None; InputError naming `progress` if it is not callable.
inline ProgressFn progress_from(const py::object& progress) {
    if (progress.is_none()) return nullptr;
    if (!PyCallable_Check(progress.ptr()))
        throw InputError("progress must be callable (done, total) -> bool or None, got " +
                         std::string(py::str(py::type::of(progress).attr("__name__"))));
    return [progress](long done, long total) {
        py::gil_scoped_acquire gil;
        const py::object keep = progress(done, total);
        return keep.is_none() || PyObject_IsTrue(keep.ptr()) == 1;
    };
}

}  // namespace myoscale::bindings
