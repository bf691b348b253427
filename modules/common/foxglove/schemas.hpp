// The JSON schemas (schema encoding `jsonschema`) that sink/foxglove advertises its channels with.
// The names are Foxglove's well-known schemas, so that the app's 3D panel draws the messages; the
// schemas themselves are written here from the field lists of Foxglove's documentation. Times are
// {sec, nsec}; bytes fields are base64 strings (message encoding `json`).
#pragma once

namespace tether::foxglove::schemas {

#define TETHER_FOXGLOVE_TIME                                                               \
  R"({"type":"object","title":"time","properties":{"sec":{"type":"integer","minimum":0},)" \
  R"("nsec":{"type":"integer","minimum":0,"maximum":999999999}}})"
#define TETHER_FOXGLOVE_VECTOR3 \
  R"({"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}})"
#define TETHER_FOXGLOVE_QUATERNION                                                                       \
  R"({"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},)" \
  R"("w":{"type":"number"}}})"
#define TETHER_FOXGLOVE_POSE                                                                      \
  R"({"type":"object","title":"foxglove.Pose","properties":{"position":)" TETHER_FOXGLOVE_VECTOR3 \
  R"(,"orientation":)" TETHER_FOXGLOVE_QUATERNION "}}"

inline constexpr const char* kPointCloud =
    R"({"title":"foxglove.PointCloud","description":"A collection of N-dimensional points","type":"object",)"
    R"("properties":{"timestamp":)" TETHER_FOXGLOVE_TIME R"(,"frame_id":{"type":"string"},"pose":)" TETHER_FOXGLOVE_POSE
    R"(,"point_stride":{"type":"integer","minimum":0,"description":"bytes between points in data"},)"
    R"("fields":{"type":"array","items":{"type":"object","title":"foxglove.PackedElementField","properties":{)"
    R"("name":{"type":"string"},"offset":{"type":"integer","minimum":0},)"
    R"("type":{"type":"integer","title":"foxglove.NumericType","description":"0 UNKNOWN, 1 UINT8, 2 INT8, 3 UINT16, 4 INT16, 5 UINT32, 6 INT32, 7 FLOAT32, 8 FLOAT64",)"
    R"("oneOf":[{"const":0,"title":"UNKNOWN"},{"const":1,"title":"UINT8"},{"const":2,"title":"INT8"},)"
    R"({"const":3,"title":"UINT16"},{"const":4,"title":"INT16"},{"const":5,"title":"UINT32"},{"const":6,"title":"INT32"},)"
    R"({"const":7,"title":"FLOAT32"},{"const":8,"title":"FLOAT64"}]}}}},)"
    R"("data":{"type":"string","contentEncoding":"base64","description":"point_stride bytes per point, little-endian"}}})";

inline constexpr const char* kFrameTransform =
    R"({"title":"foxglove.FrameTransform","description":"A transform from parent_frame_id to child_frame_id","type":"object",)"
    R"("properties":{"timestamp":)" TETHER_FOXGLOVE_TIME
    R"(,"parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},"translation":)" TETHER_FOXGLOVE_VECTOR3
    R"(,"rotation":)" TETHER_FOXGLOVE_QUATERNION "}}";

inline constexpr const char* kPoseInFrame =
    R"({"title":"foxglove.PoseInFrame","description":"A timestamped pose in a named frame","type":"object",)"
    R"("properties":{"timestamp":)" TETHER_FOXGLOVE_TIME R"(,"frame_id":{"type":"string"},"pose":)" TETHER_FOXGLOVE_POSE "}}";

inline constexpr const char* kPosesInFrame =
    R"({"title":"foxglove.PosesInFrame","description":"An array of timestamped poses in a named frame","type":"object",)"
    R"("properties":{"timestamp":)" TETHER_FOXGLOVE_TIME
    R"(,"frame_id":{"type":"string"},"poses":{"type":"array","items":)" TETHER_FOXGLOVE_POSE "}}}";

inline constexpr const char* kStatus =
    R"({"title":"tether.Status","description":"tether's state for one frame","type":"object","properties":{)"
    R"("timestamp":)" TETHER_FOXGLOVE_TIME R"(,)"
    R"("index":{"type":"integer","description":"frame number from the source"},)"
    R"("stamp":{"type":"number","description":"frame time [s]"},)"
    R"("status":{"type":"string","enum":["initializing","tracking_on_map","tracking_off_map","degraded","lost","no_scans"]},)"
    R"("num_points":{"type":"integer","description":"points after preprocessing"},)"
    R"("inlier_share":{"type":"number","description":"share of the points the scan-to-map factor kept, 0 without one"},)"
    R"("latency_ms":{"type":"number","description":"from the scan's receipt to this output [ms]"},)"
    R"("dropped_scans":{"type":"integer","description":"scans dropped before the estimator so far"},)"
    R"("position_sigma":{"type":["array","null"],"items":{"type":"number"},"description":"standard deviations of the position [m], IMU frame axes"},)"
    R"("rotation_sigma_deg":{"type":["array","null"],"items":{"type":"number"},"description":"standard deviations of the rotation [deg], IMU frame axes"},)"
    R"("covariance":{"type":["array","null"],"items":{"type":"number"},"description":"6x6 row-major, tangent [rot; trans] on the right (rad^2, m^2); null: unknown"},)"
    R"("speed":{"type":"number","description":"[m/s]"},)"
    R"("timings":{"type":"object","properties":{"preprocess_ms":{"type":"number"},"optimize_ms":{"type":"number"},)"
    R"("total_ms":{"type":"number"}}}}})";

#define TETHER_FOXGLOVE_COLOR                                                                               \
  R"({"type":"object","title":"foxglove.Color","properties":{"r":{"type":"number"},"g":{"type":"number"},)" \
  R"("b":{"type":"number"},"a":{"type":"number"}}})"

/// The entities' primitives other than spheres are listed as arrays without their items' schema:
/// this sink sends spheres only.
inline constexpr const char* kSceneUpdate =
    R"({"title":"foxglove.SceneUpdate","description":"An update to the entities of a 3D scene","type":"object",)"
    R"("properties":{"deletions":{"type":"array","items":{"type":"object","title":"foxglove.SceneEntityDeletion",)"
    R"("properties":{"timestamp":)" TETHER_FOXGLOVE_TIME R"(,"type":{"type":"integer","description":"0 MATCHING_ID, 1 ALL"},)"
    R"("id":{"type":"string"}}}},)"
    R"("entities":{"type":"array","items":{"type":"object","title":"foxglove.SceneEntity","properties":{)"
    R"("timestamp":)" TETHER_FOXGLOVE_TIME R"(,"frame_id":{"type":"string"},"id":{"type":"string"},)"
    R"("lifetime":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},)"
    R"("frame_locked":{"type":"boolean"},)"
    R"("metadata":{"type":"array","items":{"type":"object","properties":{"key":{"type":"string"},"value":{"type":"string"}}}},)"
    R"("arrows":{"type":"array"},"cubes":{"type":"array"},)"
    R"("spheres":{"type":"array","items":{"type":"object","title":"foxglove.SpherePrimitive","properties":{"pose":)" TETHER_FOXGLOVE_POSE
    R"(,"size":)" TETHER_FOXGLOVE_VECTOR3 R"(,"color":)" TETHER_FOXGLOVE_COLOR R"(}}},)"
    R"("cylinders":{"type":"array"},"lines":{"type":"array"},"triangles":{"type":"array"},"texts":{"type":"array"},)"
    R"("models":{"type":"array"}}}}}})";

#undef TETHER_FOXGLOVE_COLOR
#undef TETHER_FOXGLOVE_POSE
#undef TETHER_FOXGLOVE_QUATERNION
#undef TETHER_FOXGLOVE_VECTOR3
#undef TETHER_FOXGLOVE_TIME

}  // namespace tether::foxglove::schemas
