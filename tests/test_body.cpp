// The body model built from the MakeHuman assets (the model file the build makes).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "body/model_file.h"
#include "body/npz.h"
#include "body/smpl_npz.h"
#include "body/obj_export.h"
#include "skeleton/layout.h"
#include "common/error.h"
#include "test_data.h"
#include "test_model.h"

using namespace at;

namespace {
const BodyModel& model() { return testModel(); }

double stature(const Vertices& v, int n) {
  return v.topRows(n).col(1).maxCoeff() - v.topRows(n).col(1).minCoeff();
}

// Ray casting along +X: an odd number of crossings means inside.
bool inside(const BodyModel& m, const Vertices& v, const Eigen::Vector3d& p) {
  int crossings = 0;
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d a = v.row(t[0]).cast<double>(), b = v.row(t[1]).cast<double>(), c = v.row(t[2]).cast<double>();
    // Intersect the ray p + s (1, 0, 0), s > 0, with the triangle (in the YZ plane first).
    const Eigen::Vector2d pa(a.y() - p.y(), a.z() - p.z()), pb(b.y() - p.y(), b.z() - p.z()), pc(c.y() - p.y(), c.z() - p.z());
    auto cross = [](const Eigen::Vector2d& u, const Eigen::Vector2d& w) { return u.x() * w.y() - u.y() * w.x(); };
    const double d1 = cross(pa, pb), d2 = cross(pb, pc), d3 = cross(pc, pa);
    if (!((d1 > 0 && d2 > 0 && d3 > 0) || (d1 < 0 && d2 < 0 && d3 < 0))) continue;
    const double area = d1 + d2 + d3;
    const double x = (d2 * a.x() + d3 * b.x() + d1 * c.x()) / area;
    if (x > p.x()) ++crossings;
  }
  return crossings % 2 == 1;
}
}  // namespace

TEST(BodyModel, RestMeshIsClosedAndManifold) {
  NEED_MODEL();
  const BodyModel& m = model();
  EXPECT_EQ(m.skinVertices, 13380);
  // Every directed edge once, and its reverse once: closed, manifold, consistently oriented.
  std::map<std::pair<int, int>, int> directed;
  for (const auto& t : m.triangles) {
    ASSERT_TRUE(t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
    for (int k = 0; k < 3; ++k) ++directed[{t[k], t[(k + 1) % 3]}];
  }
  int bad = 0;
  for (const auto& [e, n] : directed) {
    auto rev = directed.find({e.second, e.first});
    if (n != 1 || rev == directed.end() || rev->second != 1) ++bad;
  }
  EXPECT_EQ(bad, 0);
  // Euler characteristic of a closed genus-0 surface.
  std::set<int> used;
  for (const auto& t : m.triangles) used.insert({t[0], t[1], t[2]});
  EXPECT_EQ(static_cast<long>(used.size()) - static_cast<long>(directed.size() / 2) + static_cast<long>(m.triangles.size()), 2);
}

TEST(BodyModel, WeightsSumToOneAndPartsCoverTheBody) {
  NEED_MODEL();
  const BodyModel& m = model();
  std::map<BodyPart, std::pair<int, double>> parts;
  for (int i = 0; i < m.skinVertices; ++i) {
    float sum = 0;
    for (const auto& w : m.skinWeights[i]) sum += w.weight;
    ASSERT_NEAR(sum, 1.0f, 1e-5f) << "vertex " << i;
    parts[m.parts[i]].first++;
    parts[m.parts[i]].second += m.templateVertices(i, 0);
  }
  EXPECT_EQ(static_cast<int>(parts.size()), static_cast<int>(BodyPart::Count));
  // Left parts on the left (+X).
  for (auto [l, r] : {std::pair{BodyPart::LHand, BodyPart::RHand}, std::pair{BodyPart::LFoot, BodyPart::RFoot},
                      std::pair{BodyPart::LUpperArm, BodyPart::RUpperArm}, std::pair{BodyPart::LShin, BodyPart::RShin}}) {
    EXPECT_GT(parts[l].second / parts[l].first, 0.05) << bodyPartName(l);
    EXPECT_LT(parts[r].second / parts[r].first, -0.05) << bodyPartName(r);
  }
}

TEST(BodyModel, ZeroPoseGivesTheShapedTemplate) {
  NEED_MODEL();
  const BodyModel& m = model();
  const Vertices shaped = shapedVertices(m, m.defaultShape());
  const JointPositions rest = regressJoints(m, shaped);
  const BodyPose zero = restPose();
  const Vertices posed = skin(m, shaped, rest, forwardKinematics(m, rest, zero), zero);
  EXPECT_LT((posed - shaped.topRows(m.skinVertices)).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(BodyModel, ElbowMovesOnlyForearmAndHand) {
  NEED_MODEL();
  const BodyModel& m = model();
  const Vertices shaped = shapedVertices(m, m.defaultShape());
  const JointPositions rest = regressJoints(m, shaped);
  BodyPose pose = restPose();
  pose[18] = Eigen::Vector3d(0, 0, 1.2);  // left elbow
  const PosedSkeleton posed = forwardKinematics(m, rest, pose);
  const Vertices v = skin(m, shaped, rest, posed, pose);
  int movedForearm = 0, forearm = 0;
  for (int i = 0; i < m.skinVertices; ++i) {
    bool driven = false;
    for (const auto& w : m.skinWeights[i]) driven |= w.weight > 0 && (w.joint == 18 || w.joint == 20 || w.joint == 22);
    const double moved = (v.row(i) - shaped.row(i)).norm();
    if (!driven) {
      ASSERT_LT(moved, 1e-6) << "vertex " << i << " (" << bodyPartName(m.parts[i]) << ") moved";
    }
    if (m.parts[i] == BodyPart::LLowerArm) {
      ++forearm;
      movedForearm += moved > 0.01;
    }
  }
  EXPECT_GT(movedForearm, forearm * 8 / 10);
  // Joints below the elbow moved, the others did not.
  EXPECT_GT((posed.joints[20] - rest[20]).norm(), 0.1);
  EXPECT_LT((posed.joints[21] - rest[21]).norm(), 1e-9);
}

TEST(BodyModel, LeftRightSymmetricWithinAMillimetre) {
  NEED_MODEL();
  const BodyModel& m = model();
  for (const std::vector<double>& shape : {m.defaultShape(), std::vector<double>{1, 0.8, 0.9, 0.2, 0.7, 0.3, 1, 0, 0}}) {
    const Vertices v = shapedVertices(m, shape);
    // Bucket vertices on a 5 mm grid, then look for each mirrored vertex among its neighbours.
    std::map<std::array<int, 3>, std::vector<int>> grid;
    auto cell = [](const Eigen::Vector3f& p) {
      return std::array<int, 3>{static_cast<int>(std::floor(p.x() / 0.005f)), static_cast<int>(std::floor(p.y() / 0.005f)),
                                static_cast<int>(std::floor(p.z() / 0.005f))};
    };
    for (int i = 0; i < m.skinVertices; ++i) grid[cell(v.row(i))].push_back(i);
    double worst = 0;
    for (int i = 0; i < m.skinVertices; ++i) {
      Eigen::Vector3f mirror = v.row(i);
      mirror.x() = -mirror.x();
      const auto c = cell(mirror);
      double best = 1e9;
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            auto it = grid.find({c[0] + dx, c[1] + dy, c[2] + dz});
            if (it == grid.end()) continue;
            for (int j : it->second) best = std::min(best, static_cast<double>((v.row(j).transpose() - mirror).norm()));
          }
      worst = std::max(worst, best);
    }
    EXPECT_LT(worst, 1e-3);
    const JointPositions j = regressJoints(m, v);
    EXPECT_LT((j[1] - Eigen::Vector3d(-j[2].x(), j[2].y(), j[2].z())).norm(), 1e-3);
    EXPECT_LT((j[20] - Eigen::Vector3d(-j[21].x(), j[21].y(), j[21].z())).norm(), 1e-3);
  }
}

TEST(BodyModel, HeightRaisesStatureMonotonically) {
  NEED_MODEL();
  const BodyModel& m = model();
  const int h = m.shapeIndex("height");
  ASSERT_GE(h, 0);
  double last = 0;
  for (double value : {0.0, 0.25, 0.5, 0.75, 1.0}) {
    std::vector<double> shape = m.defaultShape();
    shape[h] = value;
    const double s = stature(shapedVertices(m, shape), m.skinVertices);
    EXPECT_GT(s, last + 0.01) << "height " << value;
    last = s;
  }
  // The default body is an adult of plausible size.
  const double s = stature(shapedVertices(m, m.defaultShape()), m.skinVertices);
  EXPECT_GT(s, 1.5);
  EXPECT_LT(s, 1.9);
}

TEST(BodyModel, EveryJointLiesInsideTheMesh) {
  NEED_MODEL();
  const BodyModel& m = model();
  for (const std::vector<double>& shape : {m.defaultShape(), std::vector<double>{0, 0.3, 0.2, 0.9, 0.1, 0.8, 0, 1, 0},
                                           std::vector<double>{1, 1, 1, 0, 1, 0, 0, 0, 1}}) {
    const Vertices v = shapedVertices(m, shape);
    const JointPositions j = regressJoints(m, v);
    for (int k = 0; k < kBodyJoints; ++k) EXPECT_TRUE(inside(m, v, j[k])) << "joint " << jointLayout("smpl-24").joints[k];
  }
}

TEST(BodyModel, ModelFileRoundTripAndCorruptFiles) {
  NEED_MODEL();
  const BodyModel& m = model();
  const std::string path = writeTemp("model.atbm", "");
  saveBodyModel(m, path);
  const BodyModel back = loadBodyModel(path);
  EXPECT_EQ(back.templateVertices, m.templateVertices);
  EXPECT_EQ(back.triangles, m.triangles);
  EXPECT_EQ(back.shapeDirections.size(), m.shapeDirections.size());
  EXPECT_EQ(shapedVertices(back, {0.2, 0.4}), shapedVertices(m, {0.2, 0.4}));
  const std::string bytes = readText(path);
  const std::string cut = writeTemp("cut.atbm", bytes.substr(0, bytes.size() / 2));
  try {
    loadBodyModel(cut);
    FAIL() << "a truncated model loaded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cut.atbm"), std::string::npos) << e.what();
  }
  EXPECT_THROW(loadBodyModel(writeTemp("junk.atbm", "not a model at all")), InputError);
  EXPECT_THROW(loadBodyModel("/no/such/model.atbm"), InputError);
}

TEST(BodyModel, ObjExportHasUvsAndAllFaces) {
  NEED_MODEL();
  const BodyModel& m = model();
  const std::string text = objText(m, shapedVertices(m, m.defaultShape()));
  int v = 0, vt = 0, f = 0;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    v += line.rfind("v ", 0) == 0;
    vt += line.rfind("vt ", 0) == 0;
    f += line.rfind("f ", 0) == 0;
  }
  EXPECT_EQ(v, m.skinVertices);
  EXPECT_EQ(vt, static_cast<int>(m.uvs.size()));
  EXPECT_EQ(f, static_cast<int>(m.triangles.size()));
}

// A small model in SMPL's file format, written by the test: a tetrahedron around each of 24 joints.
namespace {
std::map<std::string, NpyArray> tinySmpl() {
  const int parents[24] = {-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21};
  std::vector<Eigen::Vector3d> joints(24);
  for (int j = 0; j < 24; ++j)
    joints[j] = parents[j] < 0 ? Eigen::Vector3d(0, 1, 0) : joints[parents[j]] + Eigen::Vector3d(0.05 * ((j % 3) - 1), j % 2 ? -0.1 : 0.1, 0.02);
  const int n = 24 * 4;
  std::map<std::string, NpyArray> a;
  a["v_template"] = {{std::size_t(n), 3}, {}};
  a["weights"] = {{std::size_t(n), 24}, std::vector<double>(n * 24, 0.0)};
  a["J_regressor"] = {{24, std::size_t(n)}, std::vector<double>(24 * n, 0.0)};
  a["kintree_table"] = {{2, 24}, std::vector<double>(48, 0.0)};
  a["shapedirs"] = {{std::size_t(n), 3, 2}, std::vector<double>(n * 6, 0.0)};
  a["posedirs"] = {{std::size_t(n), 3, 207}, std::vector<double>(n * 3 * 207, 0.0)};
  a["f"] = {{24 * 4, 3}, {}};
  const Eigen::Vector3d corner[4] = {{0.01, 0, 0}, {-0.01, 0, 0.01}, {-0.01, 0, -0.01}, {0, 0.015, 0}};
  for (int j = 0; j < 24; ++j) {
    for (int c = 0; c < 4; ++c) {
      const int v = 4 * j + c;
      const Eigen::Vector3d p = joints[j] + corner[c];
      for (int k = 0; k < 3; ++k) a["v_template"].values.push_back(p[k]);
      a["weights"].values[v * 24 + j] = 1.0;
      a["J_regressor"].values[j * n + v] = 0.25;
      a["shapedirs"].values[(v * 3 + 1) * 2 + 0] = 0.1 * p.y();  // beta0: taller
      a["shapedirs"].values[(v * 3 + 0) * 2 + 1] = 0.02 * c;     // beta1: something else
      for (int e = 0; e < 207; ++e) a["posedirs"].values[(v * 3 + 2) * 207 + e] = 0.001 * ((v + e) % 7 - 3);
    }
    const int b = 4 * j;
    for (const auto& t : {Eigen::Vector3i(b, b + 1, b + 2), Eigen::Vector3i(b, b + 3, b + 1), Eigen::Vector3i(b + 1, b + 3, b + 2), Eigen::Vector3i(b, b + 2, b + 3)})
      for (int k = 0; k < 3; ++k) a["f"].values.push_back(t[k]);
    a["kintree_table"].values[j] = parents[j] < 0 ? 4294967295.0 : parents[j];
    a["kintree_table"].values[24 + j] = j;
  }
  return a;
}
}  // namespace

TEST(SmplNpz, RoundTripIntoTheSameBodyModel) {
  const auto arrays = tinySmpl();
  const std::string path = writeTemp("tiny_smpl.npz", "");
  writeNpz(path, arrays);
  const BodyModel m = loadSmplNpz(path);
  ASSERT_EQ(m.skinVertices, 96);
  ASSERT_EQ(m.shapeParameters.size(), 2u);
  EXPECT_EQ(m.shapeParameters[0].name, "beta0");
  EXPECT_EQ(m.parents[0], -1);
  EXPECT_EQ(m.parents[23], 21);
  for (int i = 0; i < 96 * 3; ++i) EXPECT_FLOAT_EQ(m.templateVertices.data()[i], static_cast<float>(arrays.at("v_template").values[i]));
  // beta0 = 1 adds its direction; joints follow the vertices.
  const Vertices tall = shapedVertices(m, {1.0, 0.0});
  EXPECT_NEAR(tall(10, 1), m.templateVertices(10, 1) * 1.1f, 1e-6);
  const JointPositions j = regressJoints(m, tall);
  EXPECT_NEAR(j[2].y(), (tall(8, 1) + tall(9, 1) + tall(10, 1) + tall(11, 1)) / 4, 1e-6);
  // Zero pose: the shaped template (pose blend shapes vanish at the rest pose).
  const Vertices shaped = shapedVertices(m, {0.5, -1.0});
  const JointPositions rest = regressJoints(m, shaped);
  EXPECT_LT((skin(m, shaped, rest, forwardKinematics(m, rest, restPose()), restPose()) - shaped).cwiseAbs().maxCoeff(), 1e-6);
  // A bent elbow: the root's tetrahedron (identity transform) moves by exactly the pose blend
  // offsets, the forearm's tetrahedron moves rigidly with its joint.
  BodyPose pose = restPose();
  pose[18] = Eigen::Vector3d(0.3, 0.0, 0.9);
  const PosedSkeleton posed = forwardKinematics(m, rest, pose);
  const Vertices v = skin(m, shaped, rest, posed, pose);
  const Eigen::Matrix3d r = Eigen::AngleAxisd(pose[18].norm(), pose[18].normalized()).toRotationMatrix() - Eigen::Matrix3d::Identity();
  for (int c = 0; c < 4; ++c) {
    double blend = 0;
    for (int e = 0; e < 207; ++e) {
      const int joint = e / 9 + 1, cell = e % 9;
      const double feature = joint == 18 ? r(cell / 3, cell % 3) : 0.0;
      blend += arrays.at("posedirs").values[(c * 3 + 2) * 207 + e] * feature;
    }
    EXPECT_NEAR(v(c, 2), shaped(c, 2) + blend, 1e-5);
    EXPECT_NEAR(v(c, 0), shaped(c, 0), 1e-6);
  }
  const Eigen::Vector3d centroid = (v.row(72) + v.row(73) + v.row(74) + v.row(75)).transpose().cast<double>() / 4;  // joint 18
  EXPECT_LT((centroid - posed.joints[18]).norm(), 1e-3);
}

TEST(SmplNpz, BrokenFilesNameWhatIsWrong) {
  auto arrays = tinySmpl();
  arrays.erase("weights");
  const std::string path = writeTemp("no_weights.npz", "");
  writeNpz(path, arrays);
  try {
    loadSmplNpz(path);
    FAIL() << "loaded a model without weights";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no_weights.npz"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'weights'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(loadSmplNpz(writeTemp("junk.npz", "PK not really")), InputError);
  EXPECT_THROW(loadSmplNpz("/no/such/smpl.npz"), InputError);
}

TEST(BodyModel, ShapeParametersParseAndValidate) {
  NEED_MODEL();
  const BodyModel& m = model();
  const std::vector<double> v = parseShapeParameters(m, " height=0.9, weight=0.2 ");
  EXPECT_DOUBLE_EQ(v[m.shapeIndex("height")], 0.9);
  EXPECT_DOUBLE_EQ(v[m.shapeIndex("weight")], 0.2);
  EXPECT_DOUBLE_EQ(v[m.shapeIndex("age")], 0.5);
  EXPECT_EQ(parseShapeParameters(m, ""), m.defaultShape());
  EXPECT_THROW(parseShapeParameters(m, "heigth=0.9"), std::invalid_argument);
  EXPECT_THROW(parseShapeParameters(m, "height=1.5"), std::invalid_argument);
  EXPECT_THROW(parseShapeParameters(m, "height"), std::invalid_argument);
}

// MakeHuman's base mesh holds its hands flat, fingers straight and spread; the model's hands are
// relaxed: the fingers drawn together and bent towards the thumb, the thumb and every joint
// where they were.
TEST(BodyModel, HandsAreRelaxedNotFlatAndSpread) {
  NEED_MODEL();
  AT_DATA_FILE(obj, "makehuman/makehuman/data/3dobjs/base.obj");
  AT_DATA_FILE(rig, "makehuman/makehuman/data/rigs/default.mhskel");
  std::vector<Eigen::Vector3d> base;
  {
    std::istringstream in(readText(obj));
    std::string line;
    while (std::getline(in, line))
      if (line.rfind("v ", 0) == 0) {
        std::istringstream v(line.substr(2));
        Eigen::Vector3d p;
        v >> p.x() >> p.y() >> p.z();
        base.push_back(0.1 * p);  // decimetres
      }
  }
  const nlohmann::json joints = nlohmann::json::parse(readText(rig)).at("joints");
  const auto joint = [&](const std::string& name) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int i : joints.at(name)) sum += base.at(i);
    return Eigen::Vector3d(sum / joints.at(name).size());
  };
  const BodyModel& m = model();
  // The skin vertex at a rig joint (a fingertip), before and after.
  const auto tip = [&](const std::string& name) {
    const Eigen::Vector3d at = joint(name);
    int best = 0;
    for (int i = 0; i < m.skinVertices; ++i)
      if ((base[i] - at).squaredNorm() < (base[best] - at).squaredNorm()) best = i;
    return best;
  };
  for (const std::string side : {".L", ".R"}) {
    const int index = tip("finger2-3" + side + "____tail"), little = tip("finger5-3" + side + "____tail");
    const int middle = tip("finger3-3" + side + "____tail"), thumb = tip("finger1-3" + side + "____tail");
    const auto now = [&](int i) { return Eigen::Vector3d(m.templateVertices.row(i).cast<double>().transpose()); };
    const double spreadBefore = (base[index] - base[little]).norm(), spreadNow = (now(index) - now(little)).norm();
    const Eigen::Vector3d knuckle = joint("finger3-1" + side + "____head");
    const double turned = std::acos((base[middle] - knuckle).normalized().dot((now(middle) - knuckle).normalized())) * 180 / M_PI;
    const double toThumbBefore = (base[middle] - base[thumb]).norm(), toThumbNow = (now(middle) - now(thumb)).norm();
    std::printf("hand %s: index to little fingertip %.1f -> %.1f mm; middle fingertip turned %.1f deg about its knuckle, "
                "%.1f -> %.1f mm from the thumb's tip; the thumb's tip moved %.2f mm\n",
                side.c_str(), 1000 * spreadBefore, 1000 * spreadNow, turned, 1000 * toThumbBefore, 1000 * toThumbNow,
                1000 * (now(thumb) - base[thumb]).norm());
    EXPECT_LT(spreadNow, 0.85 * spreadBefore);
    EXPECT_GT(turned, 15.0);
    EXPECT_LT(turned, 45.0);
    EXPECT_LT(toThumbNow, 0.9 * toThumbBefore);
    EXPECT_LT((now(thumb) - base[thumb]).norm(), 1e-4);
  }
}
