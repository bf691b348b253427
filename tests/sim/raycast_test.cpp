// Ray casting against analytic primitives and the height field: known geometry, known answers.
#include "test_util.hpp"

#include <cmath>

namespace tether::sim {
namespace {

AnalyticWorld one_primitive_world(const Primitive& p, bool ground = false) {
  AnalyticWorld::Settings s;
  s.bounds = Rect{-20.0, -20.0, 20.0, 20.0};
  s.cell = 2.0;
  s.has_ground = ground;
  return AnalyticWorld(s, {p}, {});
}

Primitive box(const Vector3& center, const Vector3& half, double yaw = 0.0) {
  Primitive p;
  p.type = Primitive::Type::kBox;
  p.center = center;
  p.half = half;
  p.yaw = yaw;
  p.object = 1;
  return p;
}

TEST(SimRaycast, HitsAKnownBoxWhereItShould) {
  const AnalyticWorld world = one_primitive_world(box(Vector3(5, 0, 1), Vector3(1, 1, 1)));
  Hit hit;
  ASSERT_TRUE(world.cast(Vector3(0, 0, 1), Vector3(1, 0, 0), 100.0, hit));
  EXPECT_NEAR(hit.range, 4.0, 1e-12);
  EXPECT_NEAR(hit.normal.x(), -1.0, 1e-12);
  // Oblique: enters the face x = 4 at y = 0.5.
  const Vector3 d = Vector3(4, 0.5, 0).normalized();
  ASSERT_TRUE(world.cast(Vector3(0, 0, 1), d, 100.0, hit));
  EXPECT_NEAR(hit.range, Vector3(4, 0.5, 0).norm(), 1e-12);
  // Over the top, beside it, and out of range: nothing.
  EXPECT_FALSE(world.cast(Vector3(0, 0, 2.5), Vector3(1, 0, 0), 100.0, hit));
  EXPECT_FALSE(world.cast(Vector3(0, 1.5, 1), Vector3(1, 0, 0), 100.0, hit));
  EXPECT_FALSE(world.cast(Vector3(0, 0, 1), Vector3(1, 0, 0), 3.9, hit));
  // From the far side, and from above onto the top face.
  ASSERT_TRUE(world.cast(Vector3(10, 0, 1), Vector3(-1, 0, 0), 100.0, hit));
  EXPECT_NEAR(hit.range, 4.0, 1e-12);
  ASSERT_TRUE(world.cast(Vector3(5, 0.3, 10), Vector3(0, 0, -1), 100.0, hit));
  EXPECT_NEAR(hit.range, 8.0, 1e-12);
  EXPECT_NEAR(hit.normal.z(), 1.0, 1e-12);
}

TEST(SimRaycast, RotatedBoxCylinderEllipsoid) {
  Hit hit;
  // A box turned by 45 deg presents its edge: hit at 5 - sqrt(2).
  const AnalyticWorld rotated = one_primitive_world(box(Vector3(5, 0, 1), Vector3(1, 1, 1), M_PI / 4));
  ASSERT_TRUE(rotated.cast(Vector3(0, 0, 1), Vector3(1, 0, 0), 100.0, hit));
  EXPECT_NEAR(hit.range, 5.0 - std::sqrt(2.0), 1e-9);

  Primitive pole;
  pole.type = Primitive::Type::kCylinder;
  pole.center = Vector3(0, 6, 3);
  pole.half = Vector3(0.5, 0.5, 3);
  const AnalyticWorld poles = one_primitive_world(pole);
  ASSERT_TRUE(poles.cast(Vector3(0, 0, 1), Vector3(0, 1, 0), 100.0, hit));
  EXPECT_NEAR(hit.range, 5.5, 1e-12);
  EXPECT_FALSE(poles.cast(Vector3(0, 0, 7), Vector3(0, 1, 0), 100.0, hit));   // above its top
  ASSERT_TRUE(poles.cast(Vector3(0, 6, 10), Vector3(0, 0, -1), 100.0, hit));  // onto the cap
  EXPECT_NEAR(hit.range, 4.0, 1e-12);

  Primitive crown;
  crown.type = Primitive::Type::kEllipsoid;
  crown.center = Vector3(-8, 0, 4);
  crown.half = Vector3(2, 3, 1.5);
  const AnalyticWorld crowns = one_primitive_world(crown);
  ASSERT_TRUE(crowns.cast(Vector3(0, 0, 4), Vector3(-1, 0, 0), 100.0, hit));
  EXPECT_NEAR(hit.range, 6.0, 1e-12);
  ASSERT_TRUE(crowns.cast(Vector3(-8, 0, 0), Vector3(0, 0, 1), 100.0, hit));
  EXPECT_NEAR(hit.range, 2.5, 1e-12);
}

TEST(SimRaycast, GroundHeightFieldAndFlatFloor) {
  Hit hit;
  const AnalyticWorld flat = one_primitive_world(box(Vector3(15, 15, 1), Vector3(0.5, 0.5, 1)), true);
  const Vector3 down = Vector3(1, 0, -1).normalized();
  ASSERT_TRUE(flat.cast(Vector3(0, 0, 1.5), down, 100.0, hit));
  EXPECT_NEAR(hit.range, 1.5 * std::sqrt(2.0), 1e-12);

  // A tilted plane z = 0.1 x as a height field: the cast must land on it exactly.
  AnalyticWorld::Settings s;
  s.bounds = Rect{-20.0, -20.0, 20.0, 20.0};
  s.cell = 2.0;
  std::vector<double> heights(21 * 21);
  for (int iy = 0; iy <= 20; ++iy)
    for (int ix = 0; ix <= 20; ++ix) heights[static_cast<std::size_t>(iy) * 21 + ix] = 0.1 * (-20.0 + 2.0 * ix);
  const AnalyticWorld slope(s, {}, heights);
  for (double angle = 0.0; angle < 2.0 * M_PI; angle += 0.3) {
    const Vector3 o(1.3, -0.7, 2.0);
    const Vector3 d = Vector3(std::cos(angle), std::sin(angle), -0.25).normalized();
    ASSERT_TRUE(slope.cast(o, d, 200.0, hit)) << angle;
    const Vector3 p = o + hit.range * d;
    EXPECT_NEAR(p.z(), 0.1 * p.x(), 1e-9) << angle;
    EXPECT_NEAR(slope.ground_height(p.x(), p.y()), p.z(), 1e-9);
  }
  // Looking up at the sky: nothing.
  EXPECT_FALSE(slope.cast(Vector3(0, 0, 2), Vector3(0.3, 0.2, 1).normalized(), 200.0, hit));
}

TEST(SimRaycast, GridTraversalFindsTheNearestOfManyPrimitives) {
  // A row of boxes along x: each ray must stop at the first, whatever the cells in between.
  std::vector<Primitive> row;
  for (int i = 0; i < 10; ++i) row.push_back(box(Vector3(3.0 + 3.0 * i, 0.0, 1), Vector3(0.5, 0.5, 0.5)));
  AnalyticWorld::Settings s;
  s.bounds = Rect{-5.0, -5.0, 40.0, 10.0};
  s.cell = 1.0;
  s.has_ground = false;
  const AnalyticWorld world(s, row, {});
  Hit hit;
  ASSERT_TRUE(world.cast(Vector3(0, 0, 1), Vector3(1, 0, 0), 100.0, hit));
  EXPECT_NEAR(hit.range, 2.5, 1e-12);
  for (int i = 0; i < 9; ++i) {
    // From just behind box i, the next one is 1.5 m away, not any farther one.
    ASSERT_TRUE(world.cast(Vector3(4.0 + 3.0 * i, 0, 1), Vector3(1, 0, 0), 100.0, hit)) << i;
    EXPECT_NEAR(hit.range, 1.5, 1e-12) << i;
    // Backwards, box i itself.
    ASSERT_TRUE(world.cast(Vector3(4.0 + 3.0 * i, 0, 1), Vector3(-1, 0, 0), 100.0, hit)) << i;
    EXPECT_NEAR(hit.range, 0.5, 1e-12) << i;
  }
  // A diagonal ray through several cells meets the box at x in [8.5, 9.5] on its face y = -0.5.
  const Vector3 d = Vector3(9.0, 2.0, 0.0).normalized();
  ASSERT_TRUE(world.cast(Vector3(0, -2.5, 1), d, 100.0, hit));
  const Vector3 p = Vector3(0, -2.5, 1) + hit.range * d;
  EXPECT_NEAR(p.y(), -0.5, 1e-9);
  EXPECT_NEAR(p.x(), 9.0, 1e-9);
}

TEST(SimRaycast, IndoorWorldIsClosedAndCampusHasItsExtent) {
  const std::unique_ptr<AnalyticWorld> indoor = make_indoor_world();
  // From the middle of the hall every direction hits something within the building.
  Hit hit;
  for (int i = 0; i < 200; ++i) {
    const double az = 2.0 * M_PI * i / 200.0, el = -1.2 + 2.4 * ((i * 37) % 200) / 200.0;
    const Vector3 d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    ASSERT_TRUE(indoor->cast(Vector3(12.5, 6.2, 1.2), d, 100.0, hit)) << i;
    EXPECT_LT(hit.range, 25.0);
  }
  const std::unique_ptr<AnalyticWorld> campus = make_campus_world(Rect{-30, -30, 390, 230}, 7, 1.0);
  EXPECT_GT(campus->primitives().size(), 500u);
  EXPECT_NEAR(campus->bounds().max_x - campus->bounds().min_x, 420.0, 2.0);
  // The road centre lines are free of objects.
  for (double x = 20.0; x < 270.0; x += 1.0) EXPECT_FALSE(campus->inside(Vector3(x, 10.0, campus->ground_height(x, 10.0) + 1.0)));
}

}  // namespace
}  // namespace tether::sim
