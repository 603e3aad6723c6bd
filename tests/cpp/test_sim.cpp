// Ray caster: analytic intersections, occlusion order, camera projection consistency, BVH vs brute force.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include "holoscene/core/threads.hpp"
#include "holoscene/sim/raycast.hpp"

using holoscene::sim::RayHit;
using holoscene::sim::Scene;
using Eigen::Matrix3d;
using Eigen::Matrix4d;
using Eigen::Vector3d;

namespace {

Matrix4d pose(const Matrix3d& R, const Vector3d& t) {
  Matrix4d T = Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = t;
  return T;
}

Matrix4d translation(double x, double y, double z) { return pose(Matrix3d::Identity(), Vector3d(x, y, z)); }

RayHit cast(Scene& s, const Vector3d& o, const Vector3d& d, double tmax = 1e9) {
  s.build();
  RayHit h;
  s.intersect(o, d.normalized(), 0.0, tmax, h);
  return h;
}

}  // namespace

TEST(RayCast, BoxFaceDistanceAndNormal) {
  Scene s;
  int id = s.add_box(translation(5, 0, 0), Vector3d(2, 2, 2), 7);
  RayHit h = cast(s, Vector3d(0, 0, 0), Vector3d(1, 0, 0));
  ASSERT_EQ(h.prim_id, id);
  EXPECT_NEAR(h.t, 4.0, 1e-12);
  EXPECT_NEAR(h.normal_world.x(), -1.0, 1e-12);
  EXPECT_NEAR(h.local.x(), -1.0, 1e-12);
  // A ray passing beside the box misses it.
  EXPECT_EQ(cast(s, Vector3d(0, 1.01, 0), Vector3d(1, 0, 0)).prim_id, -1);
  // Origin inside the box: the exit face.
  RayHit in = cast(s, Vector3d(5, 0, 0), Vector3d(0, 0, 1));
  ASSERT_EQ(in.prim_id, id);
  EXPECT_NEAR(in.t, 1.0, 1e-12);
  EXPECT_NEAR(in.normal_world.z(), -1.0, 1e-12);  // faces the origin
}

TEST(RayCast, RotatedBoxMatchesAnalyticDistance) {
  Scene s;
  // Box rotated 45 degrees about z: along x its corner is at sqrt(2) * half from the centre.
  Matrix3d R = Eigen::AngleAxisd(M_PI / 4, Vector3d::UnitZ()).toRotationMatrix();
  s.add_box(pose(R, Vector3d(10, 0, 0)), Vector3d(2, 2, 1), 0);
  RayHit h = cast(s, Vector3d(0, 0, 0), Vector3d(1, 0, 0));
  ASSERT_EQ(h.prim_id, 0);
  EXPECT_NEAR(h.t, 10.0 - std::sqrt(2.0), 1e-9);
  // Ray at y = 0.5 meets the face joining the corners (10 - sqrt(2), 0) and (10, sqrt(2)), i.e. the line
  // x - y = 10 - sqrt(2) with outward normal (-1, 1) / sqrt(2).
  RayHit h2 = cast(s, Vector3d(0, 0.5, 0), Vector3d(1, 0, 0));
  EXPECT_NEAR(h2.t, 10.0 - std::sqrt(2.0) + 0.5, 1e-9);
  EXPECT_NEAR(h2.normal_world.x(), -std::sqrt(0.5), 1e-9);
  EXPECT_NEAR(h2.normal_world.y(), std::sqrt(0.5), 1e-9);
}

TEST(RayCast, SphereAnalytic) {
  Scene s;
  s.add_sphere(Vector3d(0, 0, 10), 2.0, 1);
  // Offset ray at x = 1: hit at z = 10 - sqrt(4 - 1).
  RayHit h = cast(s, Vector3d(1, 0, 0), Vector3d(0, 0, 1));
  ASSERT_EQ(h.prim_id, 0);
  EXPECT_NEAR(h.t, 10.0 - std::sqrt(3.0), 1e-12);
  Vector3d n_expected = Vector3d(1, 0, -std::sqrt(3.0)) / 2.0;
  EXPECT_NEAR((h.normal_world - n_expected).norm(), 0.0, 1e-12);
  EXPECT_EQ(cast(s, Vector3d(2.01, 0, 0), Vector3d(0, 0, 1)).prim_id, -1);
}

TEST(RayCast, CylinderSideAndCaps) {
  Scene s;
  s.add_cylinder(translation(0, 5, 0), 1.0, 3.0, 2);  // base at z = 0, top at z = 3
  // Horizontal ray at height 1.5 along +y hits the side at y = 4.
  RayHit side = cast(s, Vector3d(0, 0, 1.5), Vector3d(0, 1, 0));
  ASSERT_EQ(side.prim_id, 0);
  EXPECT_NEAR(side.t, 4.0, 1e-12);
  EXPECT_NEAR(side.normal_world.y(), -1.0, 1e-12);
  EXPECT_NEAR(side.local.z(), 1.5, 1e-12);
  // Above the top: miss; from above: hits the top cap at z = 3.
  EXPECT_EQ(cast(s, Vector3d(0, 0, 3.1), Vector3d(0, 1, 0)).prim_id, -1);
  RayHit top = cast(s, Vector3d(0.3, 5, 10), Vector3d(0, 0, -1));
  ASSERT_EQ(top.prim_id, 0);
  EXPECT_NEAR(top.t, 7.0, 1e-12);
  EXPECT_NEAR(top.normal_world.z(), 1.0, 1e-12);
  // Below the base looking up: bottom cap at z = 0.
  RayHit bottom = cast(s, Vector3d(0.0, 5.5, -2), Vector3d(0, 0, 1));
  EXPECT_NEAR(bottom.t, 2.0, 1e-12);
  // Oblique ray: check the hit lies on the surface.
  Vector3d o(-3, 2, 0.2), d = Vector3d(3, 3.2, 1.0).normalized();
  RayHit ob = cast(s, o, d);
  ASSERT_EQ(ob.prim_id, 0);
  Vector3d p = o + ob.t * d;
  EXPECT_NEAR(std::hypot(p.x(), p.y() - 5.0), 1.0, 1e-9);
}

TEST(RayCast, PlaneAndQuad) {
  Scene s;
  int ground = s.add_plane(Vector3d(0, 0, -1.5), Vector3d(0, 0, 2), 3);
  RayHit h = cast(s, Vector3d(0, 0, 0), Vector3d(1, 0, -1));
  ASSERT_EQ(h.prim_id, ground);
  EXPECT_NEAR(h.t, 1.5 * std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(h.local.x(), 1.5, 1e-12);  // plane frame u = world x for a +z normal
  EXPECT_NEAR(h.normal_world.z(), 1.0, 1e-12);
  EXPECT_EQ(cast(s, Vector3d(0, 0, 0), Vector3d(1, 0, 0.1)).prim_id, -1);

  // A vertical quad (normal -x) in front: hits within its extent from both sides.
  Matrix3d R;
  R << 0, 0, -1, 0, 1, 0, 1, 0, 0;  // local z -> world -x; local x -> world z
  int q = s.add_quad(pose(R, Vector3d(3, 0, 0)), 1.0, 2.0, 4);
  RayHit hq = cast(s, Vector3d(0, 0.9, 0.4), Vector3d(1, 0, 0));
  ASSERT_EQ(hq.prim_id, q);
  EXPECT_NEAR(hq.t, 3.0, 1e-12);
  EXPECT_NEAR(hq.local.x(), 0.4, 1e-12);
  EXPECT_NEAR(hq.local.y(), 0.9, 1e-12);
  EXPECT_NEAR(hq.normal_world.x(), -1.0, 1e-12);
  RayHit back = cast(s, Vector3d(6, 0, 0), Vector3d(-1, 0, 0));
  ASSERT_EQ(back.prim_id, q);
  EXPECT_NEAR(back.normal_world.x(), 1.0, 1e-12);
  EXPECT_NE(cast(s, Vector3d(0, 1.1, 0), Vector3d(1, 0, 0)).prim_id, q);
}

TEST(RayCast, OcclusionOrderIndependentOfInsertion) {
  for (int order = 0; order < 2; ++order) {
    Scene s;
    int near_id, far_id;
    if (order == 0) {
      near_id = s.add_box(translation(0, 0, 5), Vector3d(1, 1, 1), 0);
      far_id = s.add_sphere(Vector3d(0, 0, 10), 1.0, 1);
    } else {
      far_id = s.add_sphere(Vector3d(0, 0, 10), 1.0, 1);
      near_id = s.add_box(translation(0, 0, 5), Vector3d(1, 1, 1), 0);
    }
    EXPECT_EQ(cast(s, Vector3d(0, 0, 0), Vector3d(0, 0, 1)).prim_id, near_id);
    EXPECT_EQ(cast(s, Vector3d(0, 0.8, 0), Vector3d(0, 0, 1)).prim_id, far_id);
    // t_max below the nearest hit: nothing.
    EXPECT_EQ(cast(s, Vector3d(0, 0, 0), Vector3d(0, 0, 1), 4.0).prim_id, -1);
  }
}

TEST(RayCast, CameraDepthOfKnownBoxFaceAndProjection) {
  Scene s;
  s.add_box(translation(0.5, -0.2, 8.0), Vector3d(4, 3, 2), 5);  // front face at z = 7
  s.add_plane(Vector3d(0, 1.5, 0), Vector3d(0, -1, 0), 6);        // "ground" below (y down)
  Matrix3d K;
  K << 400, 0, 160.5, 0, 410, 120.25, 0, 0, 1;
  Matrix3d R = Eigen::AngleAxisd(0.05, Vector3d::UnitY()).toRotationMatrix();
  Matrix4d T_world_cam = pose(R, Vector3d(0.1, 0.0, 0.0));
  const int W = 320, H = 240;
  holoscene::set_num_threads(2);
  auto hits = s.cast_camera(K, T_world_cam, W, H);
  const Matrix4d T_cam_world = T_world_cam.inverse();
  int face = 0, ground = 0;
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const size_t i = static_cast<size_t>(v) * W + u;
      if (hits.prim_id[i] < 0) {
        EXPECT_TRUE(std::isinf(hits.depth[i]));
        continue;
      }
      Vector3d pw(hits.point[3 * i], hits.point[3 * i + 1], hits.point[3 * i + 2]);
      Vector3d pc = (T_cam_world * pw.homogeneous()).head<3>();
      EXPECT_NEAR(pc.z(), hits.depth[i], 1e-4 * pc.z());
      EXPECT_NEAR(pc.norm(), hits.distance[i], 1e-4 * pc.norm());
      Vector3d uv = K * pc / pc.z();
      ASSERT_NEAR(uv.x(), u, 1e-6);
      ASSERT_NEAR(uv.y(), v, 1e-6);
      Vector3d n(hits.normal[3 * i], hits.normal[3 * i + 1], hits.normal[3 * i + 2]);
      EXPECT_LT(n.dot(pw - T_world_cam.topRightCorner<3, 1>()), 0.0);  // faces the camera
      if (hits.prim_id[i] == 0 && std::abs(n.z() + 1.0) < 1e-6) {
        EXPECT_NEAR(pw.z(), 7.0, 1e-9);
        EXPECT_EQ(hits.material[i], 5);
        ++face;
      }
      if (hits.prim_id[i] == 1) ++ground;
    }
  }
  EXPECT_GT(face, 1000);
  EXPECT_GT(ground, 1000);
}

TEST(RayCast, BvhMatchesBruteForce) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> U(-20, 20), S(0.2, 2.0), A(-M_PI, M_PI);
  Scene s;
  for (int i = 0; i < 300; ++i) {
    Matrix3d R = (Eigen::AngleAxisd(A(rng), Vector3d::UnitZ()) * Eigen::AngleAxisd(A(rng) * 0.2, Vector3d::UnitX()))
                     .toRotationMatrix();
    Vector3d t(U(rng), U(rng), U(rng));
    switch (i % 4) {
      case 0: s.add_box(pose(R, t), Vector3d(S(rng), S(rng), S(rng)), i); break;
      case 1: s.add_cylinder(pose(R, t), S(rng) / 2, S(rng), i); break;
      case 2: s.add_sphere(t, S(rng) / 2, i); break;
      default: s.add_quad(pose(R, t), S(rng), S(rng), i); break;
    }
  }
  s.build();
  // Brute force: one scene per primitive.
  std::vector<Scene> singles(300);
  for (int i = 0; i < 300; ++i) {
    const auto& p = s.primitive(i);
    switch (p.type) {
      case holoscene::sim::PrimitiveType::Box: singles[i].add_box(p.T_world_prim, p.params, i); break;
      case holoscene::sim::PrimitiveType::Cylinder:
        singles[i].add_cylinder(p.T_world_prim, p.params[0], p.params[1], i);
        break;
      case holoscene::sim::PrimitiveType::Sphere:
        singles[i].add_sphere(p.T_world_prim.topRightCorner<3, 1>(), p.params[0], i);
        break;
      default: singles[i].add_quad(p.T_world_prim, p.params[0], p.params[1], i); break;
    }
    singles[i].build();
  }
  std::normal_distribution<double> N(0, 1);
  int hits = 0;
  for (int r = 0; r < 2000; ++r) {
    Vector3d o(U(rng), U(rng), U(rng)), d(N(rng), N(rng), N(rng));
    d.normalize();
    RayHit h;
    s.intersect(o, d, 0.0, 1e9, h);
    double best = std::numeric_limits<double>::infinity();
    int best_id = -1;
    for (int i = 0; i < 300; ++i) {
      RayHit hi;
      if (singles[i].intersect(o, d, 0.0, 1e9, hi) && hi.t < best) {
        best = hi.t;
        best_id = i;
      }
    }
    ASSERT_EQ(h.prim_id, best_id) << "ray " << r;
    if (best_id >= 0) {
      EXPECT_NEAR(h.t, best, 1e-9);
      ++hits;
    }
  }
  EXPECT_GT(hits, 100);
}

TEST(RayCast, CastRaysMatchesIntersect) {
  Scene s;
  s.add_box(translation(4, 0, 0.5), Vector3d(1, 8, 1), 0);
  s.add_cylinder(translation(2, 1, 0), 0.3, 2.0, 1);
  std::vector<double> o, d;
  const int n = 181;
  for (int i = 0; i < n; ++i) {
    const double a = -M_PI / 2 + M_PI * i / (n - 1);
    o.insert(o.end(), {0.0, 0.0, 0.5});
    d.insert(d.end(), {2 * std::cos(a), 2 * std::sin(a), 0.0});  // not unit: normalised inside
  }
  std::vector<double> dist(n);
  std::vector<int32_t> ids(n);
  s.cast_rays(o.data(), d.data(), n, 30.0, dist.data(), ids.data());
  int box = 0;
  for (int i = 0; i < n; ++i) {
    const double a = -M_PI / 2 + M_PI * i / (n - 1);
    if (ids[i] == 0 && std::abs(std::sin(a)) < 0.2) {
      EXPECT_NEAR(dist[i], 3.5 / std::cos(a), 1e-9);  // front face of the box at x = 3.5
      ++box;
    }
    if (ids[i] < 0) EXPECT_TRUE(std::isinf(dist[i]));
  }
  EXPECT_GT(box, 5);
  // max_range shorter than the box: misses.
  s.cast_rays(o.data(), d.data(), n, 1.0, dist.data(), ids.data());
  for (int i = 0; i < n; ++i) EXPECT_EQ(ids[i], -1);
}

TEST(RayCast, OcclusionAgreesWithClosestHit) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-10, 10);
  Scene s;
  for (int i = 0; i < 100; ++i) s.add_sphere(Vector3d(U(rng), U(rng), U(rng)), 0.8, 0);
  s.add_plane(Vector3d(0, 0, -12), Vector3d(0, 0, 1), 1);
  s.build();
  std::normal_distribution<double> N(0, 1);
  std::vector<double> o, d;
  const int n = 3000;
  for (int i = 0; i < n; ++i) {
    o.insert(o.end(), {U(rng), U(rng), U(rng)});
    d.insert(d.end(), {N(rng), N(rng), N(rng)});
  }
  std::vector<double> dist(n);
  std::vector<int32_t> ids(n);
  std::vector<uint8_t> occ(n);
  for (double range : {3.0, 1e6}) {
    s.cast_rays(o.data(), d.data(), n, range, dist.data(), ids.data());
    s.cast_occlusion(o.data(), d.data(), n, range, occ.data());
    int hits = 0;
    for (int i = 0; i < n; ++i) {
      ASSERT_EQ(occ[i] != 0, ids[i] >= 0) << "ray " << i << " range " << range;
      hits += occ[i];
    }
    EXPECT_GT(hits, 100);
    EXPECT_LT(hits, n);
  }
}

TEST(RayCast, DegenerateCentroidsAndEmptyScene) {
  // All primitives share one centroid: the BVH cannot split them and must still find the closest hit.
  Scene s;
  for (int i = 1; i <= 40; ++i) s.add_sphere(Vector3d(0, 0, 10), 0.1 * i, i);
  RayHit h = cast(s, Vector3d(0, 0, 0), Vector3d(0, 0, 1));
  ASSERT_EQ(h.prim_id, 39);  // the largest sphere (radius 4) is hit first
  EXPECT_NEAR(h.t, 6.0, 1e-12);
  Scene empty;
  EXPECT_EQ(cast(empty, Vector3d(0, 0, 0), Vector3d(1, 0, 0)).prim_id, -1);
  auto hits = empty.cast_camera(Matrix3d::Identity(), Matrix4d::Identity(), 4, 3);
  for (int id : hits.prim_id) EXPECT_EQ(id, -1);
}

TEST(RayCast, RejectsBadInput) {
  Scene s;
  Matrix4d scaled = Matrix4d::Identity();
  scaled(0, 0) = 2.0;
  EXPECT_THROW(s.add_box(scaled, Vector3d(1, 1, 1), 0), std::invalid_argument);
  EXPECT_THROW(s.add_box(Matrix4d::Identity(), Vector3d(1, 0, 1), 0), std::invalid_argument);
  EXPECT_THROW(s.add_sphere(Vector3d(0, 0, 0), -1.0, 0), std::invalid_argument);
  EXPECT_THROW(s.add_plane(Vector3d(0, 0, 0), Vector3d(0, 0, 0), 0), std::invalid_argument);
  EXPECT_THROW(s.add_cylinder(Matrix4d::Identity(), 1.0, std::nan(""), 0), std::invalid_argument);
  Matrix3d K = Matrix3d::Identity();
  EXPECT_THROW(s.cast_camera(K, Matrix4d::Identity(), 0, 10), std::invalid_argument);
  double o[3] = {0, 0, 0}, d[3] = {0, 0, 0}, dist;
  int32_t id;
  EXPECT_THROW(s.cast_rays(o, d, 1, 10.0, &dist, &id), std::invalid_argument);
  EXPECT_THROW(s.primitive(3), std::invalid_argument);
}
