// laser_node._icp: the private binding behind src/laser_node/icp.py.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <pcl/console/print.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "laser_node/icp_aligner.h"
#include "laser_node/pcd_io.h"

namespace py = pybind11;
using namespace laser_node;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using Matrix4 = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;

// The one check of what Python hands over (laser_node.icp passes the arrays
// through as given): a bad array is a ValueError that names it and what is
// wrong with it. Behind it, the aligner and PCD I/O take their input as valid.

std::string shapeText(const py::array& a) {
  std::string shape = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(a.shape(i));
  return shape + (a.ndim() == 1 ? ",)" : ")");
}

// As numpy has it, dtype unchanged: any real number type, nothing else (a
// forced cast would take complex, bool, objects and strings as numbers).
py::array asNumeric(const py::handle& obj, const std::string& what) {
  py::array raw = py::array::ensure(obj);
  if (!raw) {
    PyErr_Clear();
    throw py::value_error(what + " must be a real numeric array, got " +
                          std::string(py::str(py::type::of(obj).attr("__name__"))));
  }
  const char kind = raw.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::value_error(what + " must be a real numeric array, got dtype " +
                          std::string(py::str(raw.dtype())));
  return raw;
}

// float64, C order: converted without a Python loop (float32 copied once).
Array asFiniteDoubles(const py::array& raw, const std::string& what, const char* values) {
  Array a = Array::ensure(raw);
  if (!std::all_of(a.data(), a.data() + a.size(), [](double v) { return std::isfinite(v); }))
    throw py::value_error(what + " contains NaN or infinite " + values);
  return a;
}

// `need`: why at least `min_points` (ICP's 3, a PCD file's 1).
Array asPoints(const py::handle& obj, const std::string& what, py::ssize_t min_points,
               const char* need) {
  const py::array raw = asNumeric(obj, what);
  if (raw.ndim() != 2 || (raw.shape(1) != 2 && raw.shape(1) != 3))
    throw py::value_error(what + " must have shape (N, 2) or (N, 3), got " + shapeText(raw));
  if (raw.shape(0) < min_points)
    throw py::value_error(what + " has " + std::to_string(raw.shape(0)) + " point(s); " + need);
  return asFiniteDoubles(raw, what, "coordinates");
}

Array asCloud(const py::handle& obj, const char* what) {
  return asPoints(obj, what, 3, "ICP needs at least 3");
}

// One unit line normal (or a zero row: no constraint) per target point.
Array asNormals(const py::handle& obj, py::ssize_t rows) {
  const std::string what = "target_normals";
  const py::array raw = asNumeric(obj, what);
  if (raw.ndim() != 2 || raw.shape(0) != rows || (raw.shape(1) != 2 && raw.shape(1) != 3))
    throw py::value_error(what + " must have shape (" + std::to_string(rows) +
                          ", 2) like the target, got " + shapeText(raw));
  Array a = Array::ensure(raw);
  const auto n = a.unchecked<2>();
  for (py::ssize_t i = 0; i < rows; ++i) {
    const double length = std::hypot(n(i, 0), n(i, 1));
    if (!std::isfinite(length) || (length != 0.0 && std::abs(length - 1.0) > 1e-3))
      throw py::value_error(what + " row " + std::to_string(i) + " is neither a unit vector nor zero");
  }
  return a;
}

Eigen::Map<const RowPoints> view(const Array& a) {
  return Eigen::Map<const RowPoints>(a.data(), a.shape(0), a.shape(1));
}

// None: the identity. (x, y, yaw) is turned into a matrix by laser_node.icp.
Eigen::Matrix4d asGuess(const py::handle& obj) {
  if (obj.is_none()) return Eigen::Matrix4d::Identity();
  const std::string what = "initial_guess";
  const py::array raw = asNumeric(obj, what);
  if (raw.ndim() != 2 || raw.shape(0) != 4 || raw.shape(1) != 4)
    throw py::value_error(what + " must be a 4x4 matrix or (x, y, yaw), got shape " + shapeText(raw));
  const Array a = asFiniteDoubles(raw, what, "values");
  return Eigen::Map<const Matrix4>(a.data());
}

py::tuple toTuple(const IcpResult& r) {
  return py::make_tuple(Matrix4(r.transform), r.fitness_score, r.rms, r.converged, r.iterations,
                        r.inlier_fraction);
}

template <typename F>
py::tuple withoutGil(F f) {
  IcpResult r;
  {
    py::gil_scoped_release release;
    r = f();
  }
  return toTuple(r);
}

IcpMetric parseMetric(const std::string& m) {
  if (m == "point_to_point") return IcpMetric::PointToPoint;
  if (m == "point_to_line") return IcpMetric::PointToLine;
  throw py::value_error("metric must be 'point_to_point' or 'point_to_line', got '" + m + "'");
}

}  // namespace

PYBIND11_MODULE(_icp, m) {
  m.doc() = "PCL ICP for planar scans (private: use laser_node.icp)";
  // Results carry the outcome (converged, iterations); PCL's own console
  // errors, e.g. per frame without correspondences, would only flood the logs.
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);

  py::register_exception<PcdError>(m, "PcdIoError", PyExc_ValueError);

  py::class_<IcpAligner>(m, "Aligner")
      .def(py::init([](int max_iterations, double transformation_epsilon,
                       double euclidean_fitness_epsilon, double max_correspondence_distance,
                       const std::string& metric, double normal_radius, double voxel_size,
                       std::vector<double> coarse_distances, int coarse_max_iterations,
                       double fitness_max_range) {
             IcpConfig c{};  // every field set below, from laser_node.icp.IcpParams
             c.max_iterations = max_iterations;
             c.transformation_epsilon = transformation_epsilon;
             c.euclidean_fitness_epsilon = euclidean_fitness_epsilon;
             c.max_correspondence_distance = max_correspondence_distance;
             c.metric = parseMetric(metric);
             c.normal_radius = normal_radius;
             c.voxel_size = voxel_size;
             c.coarse_distances = std::move(coarse_distances);
             c.coarse_max_iterations = coarse_max_iterations;
             c.fitness_max_range = fitness_max_range;
             return std::make_unique<IcpAligner>(std::move(c));
           }),
           py::kw_only(), py::arg("max_iterations"), py::arg("transformation_epsilon"),
           py::arg("euclidean_fitness_epsilon"), py::arg("max_correspondence_distance"),
           py::arg("metric"), py::arg("normal_radius"), py::arg("voxel_size"),
           py::arg("coarse_distances"), py::arg("coarse_max_iterations"),
           py::arg("fitness_max_range"))
      .def("set_reference",
           [](IcpAligner& self, const py::object& points) {
             Array a = asCloud(points, "reference");
             py::gil_scoped_release release;
             self.setReference(view(a));
           })
      .def_property_readonly("has_reference", &IcpAligner::hasReference)
      .def("reference_points", &IcpAligner::referencePoints)
      .def("reference_normals", &IcpAligner::referenceNormals)
      .def("align",
           [](const IcpAligner& self, const py::object& source, const py::object& target,
              const py::object& guess, bool warm) {
             Array s = asCloud(source, "source"), t = asCloud(target, "target");
             const Eigen::Matrix4d g = asGuess(guess);
             return withoutGil([&] { return self.align(view(s), view(t), g, warm); });
           },
           py::arg("source"), py::arg("target"), py::arg("guess"), py::arg("warm_start"))
      .def("align_with_normals",
           [](const IcpAligner& self, const py::object& source, const py::object& target,
              const py::object& normals, const py::object& guess, bool warm) {
             Array s = asCloud(source, "source"), t = asCloud(target, "target");
             Array n = asNormals(normals, t.shape(0));
             const Eigen::Matrix4d g = asGuess(guess);
             return withoutGil([&] {
               const Eigen::Map<const RowPoints> nv = view(n);
               const PointsRef nr(nv);
               return self.alignWithNormals(view(s), view(t), nr, g, warm);
             });
           },
           py::arg("source"), py::arg("target"), py::arg("target_normals"), py::arg("guess"),
           py::arg("warm_start"))
      .def("align_to_reference",
           [](const IcpAligner& self, const py::object& source, const py::object& guess,
              bool warm) {
             Array s = asCloud(source, "source");
             const Eigen::Matrix4d g = asGuess(guess);
             return withoutGil([&] { return self.alignToReference(view(s), g, warm); });
           },
           py::arg("source"), py::arg("guess"), py::arg("warm_start"))
      .def("align_reference_onto",
           [](const IcpAligner& self, const py::object& live, const py::object& guess,
              bool warm) {
             Array s = asCloud(live, "live");
             const Eigen::Matrix4d g = asGuess(guess);
             return withoutGil([&] { return self.alignReferenceOnto(view(s), g, warm); });
           },
           py::arg("live"), py::arg("guess"), py::arg("warm_start"));

  m.def("read_pcd", [](const std::string& path) {
    py::gil_scoped_release release;
    return readPcd(path);
  });
  m.def(
      "write_pcd",
      [](const std::string& path, const py::object& points, bool binary) {
        Array a = asPoints(points, "points", 1, "a PCD file needs at least 1");
        py::gil_scoped_release release;
        writePcd(path, view(a), binary);
      },
      py::arg("path"), py::arg("points"), py::arg("binary"));
}
