#pragma once
/// @file raycast.hpp
/// CPU ray caster over a scene of analytic primitives (box, cylinder, sphere, infinite plane, quad),
/// used by the simulators to render GT depth/normals/ids for cameras and ranges for laser scanners.
///
/// Conventions:
/// - Poses are rigid homogeneous 4x4 matrices T_world_prim (a rotation part that is not orthonormal
///   is rejected with std::invalid_argument).
/// - Camera frame as OpenCV: x right, y down, z forward; pixel (u, v) has its centre at integer
///   coordinates, so the ray of pixel (u, v) is K^-1 (u, v, 1)^T.
/// - Box: centred on its frame origin, extents size/2 along local x, y, z.
/// - Cylinder: axis = local +z, BASE at local z = 0, top at z = height (closed by two caps).
/// - Sphere: centre + radius; its local frame is world-aligned at the centre.
/// - Plane: infinite, through `point` with unit `normal`; local frame (u, v, n) built from the normal
///   (n = world +z gives u = world x, v = world y), local coordinates measured from `point`.
/// - Quad: thin rectangle, local x in [-w/2, w/2], y in [-h/2, h/2], z = 0, normal = local +z;
///   hit from both sides.
/// Normals returned by the casters always face the ray origin.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace holoscene::sim {

/// Kind of an analytic primitive.
enum class PrimitiveType : int { Box = 0, Cylinder = 1, Sphere = 2, Plane = 3, Quad = 4 };

/// One primitive of a Scene (see the file comment for the meaning of its local frame).
struct Primitive {
  PrimitiveType type = PrimitiveType::Box;  ///< kind of primitive
  Eigen::Matrix4d T_world_prim = Eigen::Matrix4d::Identity();  ///< pose of the local frame in the world
  Eigen::Vector3d params = Eigen::Vector3d::Zero();  ///< box: size; cylinder: (radius, height, 0);
                                                     ///< sphere: (radius, 0, 0); quad: (width, height, 0)
  int material = 0;                                  ///< user material id, returned with every hit
};

/// Result of intersecting one ray with the scene.
struct RayHit {
  double t = 0.0;                 ///< ray parameter of the hit (distance if the direction is unit)
  int prim_id = -1;               ///< index of the primitive hit, -1 on miss
  Eigen::Vector3d normal_world;   ///< unit normal at the hit, facing the ray origin
  Eigen::Vector3d local;          ///< hit point in the primitive's local frame
};

/// Per-pixel output of Scene::cast_camera; all buffers are row-major H x W (x3 for vectors).
struct CameraHits {
  int width = 0;                  ///< image width W
  int height = 0;                 ///< image height H
  std::vector<float> depth;       ///< z in the camera frame, +inf on miss
  std::vector<float> distance;    ///< Euclidean distance from the camera centre, +inf on miss
  std::vector<int32_t> prim_id;   ///< primitive index, -1 on miss
  std::vector<int32_t> material;  ///< material id of the primitive, -1 on miss
  std::vector<double> point;      ///< world hit point (x3), NaN on miss
  std::vector<float> normal;      ///< world unit normal facing the camera (x3), 0 on miss
  std::vector<double> local;      ///< hit point in the primitive's local frame (x3), NaN on miss
};

/// A scene of primitives with a bounding-volume hierarchy over the finite ones (planes are tested
/// against every ray). Adding a primitive invalidates the BVH; it is rebuilt lazily on the next cast
/// (or explicitly with build()). Casting is thread-safe once built; adding is not.
class Scene {
 public:
  /// Adds a box centred on T_world_box with full extents `size` (all > 0). Returns its prim id.
  int add_box(const Eigen::Matrix4d& T_world_box, const Eigen::Vector3d& size, int material);
  /// Adds a closed cylinder: axis local +z, base at local z = 0, top at z = height. Returns its prim id.
  int add_cylinder(const Eigen::Matrix4d& T_world_prim, double radius, double height, int material);
  /// Adds a sphere. Returns its prim id.
  int add_sphere(const Eigen::Vector3d& center, double radius, int material);
  /// Adds an infinite plane through `point` with normal `normal` (normalised here). Returns its prim id.
  int add_plane(const Eigen::Vector3d& point, const Eigen::Vector3d& normal, int material);
  /// Adds a two-sided rectangle of width x height in the local z = 0 plane, centred. Returns its prim id.
  int add_quad(const Eigen::Matrix4d& T_world_quad, double width, double height, int material);

  /// Number of primitives.
  int size() const { return static_cast<int>(prims_.size()); }
  /// Primitive `id` (throws std::invalid_argument when out of range).
  const Primitive& primitive(int id) const;
  /// World axis-aligned bounds of primitive `id` (planes: +-inf).
  void bounds(int id, Eigen::Vector3d& lo, Eigen::Vector3d& hi) const;

  /// Builds the BVH now (otherwise done by the first cast after a change). Not thread-safe.
  void build();

  /// Closest hit of the ray origin + t * direction with t in (t_min, t_max]. Requires a built scene
  /// (call build() first). Returns false on miss.
  bool intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_min, double t_max,
                 RayHit& hit) const;

  /// True if the ray hits anything with t in (t_min, t_max] (any-hit query: stops at the first hit found;
  /// for shadow rays). Requires a built scene.
  bool occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_min, double t_max) const;

  /// Renders a pinhole camera (OpenCV frame) of intrinsics K at pose T_world_cam, width x height
  /// pixels, in parallel over rows.
  CameraHits cast_camera(const Eigen::Matrix3d& K, const Eigen::Matrix4d& T_world_cam, int width, int height);

  /// Casts n rays (origins and directions as n x 3 row-major arrays; directions need not be unit, they
  /// are normalised, zero ones are rejected). Writes the distance (+inf when nothing within max_range)
  /// and the prim id (-1 on miss) of each ray.
  void cast_rays(const double* origins, const double* directions, int n, double max_range, double* distance,
                 int32_t* prim_id);

  /// Any-hit version of cast_rays: occluded[i] = 1 if ray i hits something within max_range, else 0.
  void cast_occlusion(const double* origins, const double* directions, int n, double max_range, uint8_t* occluded);

 private:
  template <bool AnyHit>
  bool traverse(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_min, double t_max,
                RayHit& hit) const;
  struct Node {
    float lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};  // bounds
    int left_or_first = 0;  // inner: index of the left child (right = left + 1); leaf: first item
    int count = 0;          // leaf: number of items (> 0); inner: 0
  };
  struct Cached {
    Eigen::Matrix3d R_prim_world;  // rotation world -> prim
    Eigen::Vector3d t_prim_world;  // translation world -> prim
  };
  int push(Primitive p);
  void build_recursive(int node, int begin, int end, std::vector<Eigen::Vector3d>& centroids,
                       std::vector<Eigen::Vector3d>& los, std::vector<Eigen::Vector3d>& his);
  bool intersect_prim(int id, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                      double& t, Eigen::Vector3d& n_local, Eigen::Vector3d& local) const;

  std::vector<Primitive> prims_;
  std::vector<Cached> cache_;
  std::vector<int> planes_;  // ids of infinite primitives
  std::vector<int> items_;   // finite prim ids ordered by the BVH leaves
  std::vector<Node> nodes_;
  bool built_ = false;
};

}  // namespace holoscene::sim
