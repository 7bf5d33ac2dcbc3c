#include "reference_evaluator.hpp"

#include <cmath>
#include <cstring>
#include <stdexcept>

namespace pathkd::test {
namespace {

RefMat identity() { return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; }

RefMat mul(const RefMat& a, const RefMat& b) {
  RefMat r{};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k) r[i * 4 + j] += a[i * 4 + k] * b[k * 4 + j];
  return r;
}

// Rotation matrix of a unit quaternion (x, y, z, w), row-major.
RefMat rotation(const std::vector<double>& q) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  return {1 - 2 * y * y - 2 * z * z,
          2 * x * y - 2 * w * z,
          2 * x * z + 2 * w * y,
          0,
          2 * x * y + 2 * w * z,
          1 - 2 * x * x - 2 * z * z,
          2 * y * z - 2 * w * x,
          0,
          2 * x * z - 2 * w * y,
          2 * y * z + 2 * w * x,
          1 - 2 * x * x - 2 * y * y,
          0,
          0,
          0,
          0,
          1};
}

std::vector<double> textbook_slerp(std::vector<double> a, std::vector<double> b, double s) {
  double c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  if (c < 0) {
    for (double& v : b) v = -v;
    c = -c;
  }
  std::vector<double> r(4);
  if (c > 1 - 1e-9) {
    for (int i = 0; i < 4; ++i) r[i] = a[i] + s * (b[i] - a[i]);
  } else {
    const double omega = std::acos(c);
    const double ka = std::sin((1 - s) * omega) / std::sin(omega);
    const double kb = std::sin(s * omega) / std::sin(omega);
    for (int i = 0; i < 4; ++i) r[i] = ka * a[i] + kb * b[i];
  }
  const double n = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]);
  for (double& v : r) v /= n;
  return r;
}

int type_components(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      throw std::runtime_error("reference: unsupported accessor type");
  }
}

}  // namespace

ReferenceEvaluator::ReferenceEvaluator(const std::string& path) {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader([](tinygltf::Image*, const int, std::string*, std::string*, int, int,
                           const unsigned char*, int, void*) { return true; },
                        nullptr);
  std::string err, warn;
  const bool glb = path.size() > 4 && path.substr(path.size() - 4) == ".glb";
  const bool ok = glb ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                      : loader.LoadASCIIFromFile(&model, &err, &warn, path);
  if (!ok) throw std::runtime_error("reference: " + err);
  parent_.assign(model.nodes.size(), -1);
  for (size_t i = 0; i < model.nodes.size(); ++i)
    for (int c : model.nodes[i].children) parent_[c] = static_cast<int>(i);
}

std::vector<double> ReferenceEvaluator::read(int index) const {
  const tinygltf::Accessor& a = model.accessors.at(index);
  const int n = type_components(a.type);
  std::vector<double> out(a.count * n, 0.0);
  if (a.bufferView < 0) return out;
  const tinygltf::BufferView& v = model.bufferViews.at(a.bufferView);
  const unsigned char* base = model.buffers.at(v.buffer).data.data() + v.byteOffset + a.byteOffset;
  const int csize = tinygltf::GetComponentSizeInBytes(a.componentType);
  const size_t stride = v.byteStride ? v.byteStride : size_t(csize) * n;
  for (size_t e = 0; e < a.count; ++e) {
    for (int c = 0; c < n; ++c) {
      const unsigned char* p = base + e * stride + c * csize;
      double value = 0;
      switch (a.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: {
          float f;
          std::memcpy(&f, p, 4);
          value = f;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
          value = a.normalized ? *p / 255.0 : *p;
          break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
          uint16_t u;
          std::memcpy(&u, p, 2);
          value = a.normalized ? u / 65535.0 : u;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
          uint32_t u;
          std::memcpy(&u, p, 4);
          value = u;
          break;
        }
        default:
          throw std::runtime_error("reference: unsupported component type");
      }
      out[e * n + c] = value;
    }
  }
  if (a.sparse.isSparse) throw std::runtime_error("reference: sparse accessors not handled");
  return out;
}

std::vector<double> ReferenceEvaluator::channel_value(int anim, int channel, double t) const {
  const tinygltf::Animation& an = model.animations.at(anim);
  const tinygltf::AnimationChannel& ch = an.channels.at(channel);
  const tinygltf::AnimationSampler& s = an.samplers.at(ch.sampler);
  const std::vector<double> times = read(s.input);
  const std::vector<double> values = read(s.output);
  const bool cubic = s.interpolation == "CUBICSPLINE";
  const size_t keys = times.size();
  const size_t n = values.size() / keys / (cubic ? 3 : 1);
  auto value = [&](size_t k, int part) {  // part: 0 in-tangent, 1 value, 2 out-tangent
    std::vector<double> v(n);
    const size_t base = cubic ? (3 * k + part) * n : k * n;
    for (size_t i = 0; i < n; ++i) v[i] = values[base + i];
    return v;
  };
  const bool rot = ch.target_path == "rotation";
  auto unit = [&](std::vector<double> v) {
    if (!rot) return v;
    double len = 0;
    for (double x : v) len += x * x;
    for (double& x : v) x /= std::sqrt(len);
    return v;
  };
  if (t <= times[0]) return unit(value(0, 1));
  if (t >= times[keys - 1]) return unit(value(keys - 1, 1));
  size_t k = 0;
  while (!(times[k] <= t && t < times[k + 1])) ++k;
  const double td = times[k + 1] - times[k];
  const double s01 = (t - times[k]) / td;
  if (s.interpolation == "STEP") return unit(value(k, 1));
  if (!cubic) {
    if (rot) return textbook_slerp(value(k, 1), value(k + 1, 1), s01);
    std::vector<double> a = value(k, 1), b = value(k + 1, 1);
    for (size_t i = 0; i < n; ++i) a[i] = (1 - s01) * a[i] + s01 * b[i];
    return a;
  }
  const double s2 = s01 * s01, s3 = s2 * s01;
  std::vector<double> p0 = value(k, 1), m0 = value(k, 2), p1 = value(k + 1, 1),
                      m1 = value(k + 1, 0);
  std::vector<double> r(n);
  for (size_t i = 0; i < n; ++i) {
    r[i] = (2 * s3 - 3 * s2 + 1) * p0[i] + (s3 - 2 * s2 + s01) * td * m0[i] +
           (-2 * s3 + 3 * s2) * p1[i] + (s3 - s2) * td * m1[i];
  }
  return unit(r);
}

RefMat ReferenceEvaluator::local(int node, int anim, double t) const {
  const tinygltf::Node& n = model.nodes.at(node);
  if (n.matrix.size() == 16) {
    RefMat m;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m[r * 4 + c] = n.matrix[c * 4 + r];
    return m;
  }
  std::vector<double> tr = n.translation.empty() ? std::vector<double>{0, 0, 0} : n.translation;
  std::vector<double> ro = n.rotation.empty() ? std::vector<double>{0, 0, 0, 1} : n.rotation;
  std::vector<double> sc = n.scale.empty() ? std::vector<double>{1, 1, 1} : n.scale;
  if (anim >= 0) {
    const auto& channels = model.animations.at(anim).channels;
    for (size_t c = 0; c < channels.size(); ++c) {
      if (channels[c].target_node != node) continue;
      const std::string& path = channels[c].target_path;
      if (path == "translation") tr = channel_value(anim, static_cast<int>(c), t);
      if (path == "rotation") ro = channel_value(anim, static_cast<int>(c), t);
      if (path == "scale") sc = channel_value(anim, static_cast<int>(c), t);
    }
  }
  RefMat T = identity(), S = identity();
  T[3] = tr[0];
  T[7] = tr[1];
  T[11] = tr[2];
  S[0] = sc[0];
  S[5] = sc[1];
  S[10] = sc[2];
  return mul(mul(T, rotation(ro)), S);
}

RefMat ReferenceEvaluator::world(int node, int anim, double t) const {
  const RefMat l = local(node, anim, t);
  return parent_[node] < 0 ? l : mul(world(parent_[node], anim, t), l);
}

std::vector<double> ReferenceEvaluator::weights(int node, int anim, double t) const {
  const tinygltf::Node& n = model.nodes.at(node);
  std::vector<double> w = n.weights;
  if (w.empty()) w = model.meshes.at(n.mesh).weights;
  if (anim >= 0) {
    const auto& channels = model.animations.at(anim).channels;
    for (size_t c = 0; c < channels.size(); ++c) {
      if (channels[c].target_node == node && channels[c].target_path == "weights") {
        w = channel_value(anim, static_cast<int>(c), t);
      }
    }
  }
  if (w.empty()) w.assign(model.meshes.at(n.mesh).primitives.at(0).targets.size(), 0.0);
  return w;
}

std::vector<double> ReferenceEvaluator::positions(int node, int anim, double t) const {
  const tinygltf::Node& n = model.nodes.at(node);
  const tinygltf::Mesh& mesh = model.meshes.at(n.mesh);
  const std::vector<double> w = weights(node, anim, t);
  std::vector<RefMat> joints;
  if (n.skin >= 0) {
    const tinygltf::Skin& skin = model.skins.at(n.skin);
    std::vector<double> ibm;
    if (skin.inverseBindMatrices >= 0) ibm = read(skin.inverseBindMatrices);
    for (size_t j = 0; j < skin.joints.size(); ++j) {
      RefMat inv = identity();
      if (!ibm.empty()) {
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) inv[r * 4 + c] = ibm[16 * j + c * 4 + r];
      }
      joints.push_back(mul(world(skin.joints[j], anim, t), inv));
    }
  }
  const RefMat node_world = world(node, anim, t);
  std::vector<double> out;
  for (const tinygltf::Primitive& p : mesh.primitives) {
    if (p.mode != -1 && p.mode < 4) continue;
    std::vector<double> pos = read(p.attributes.at("POSITION"));
    for (size_t k = 0; k < p.targets.size(); ++k) {
      if (!p.targets[k].count("POSITION") || w[k] == 0) continue;
      const std::vector<double> d = read(p.targets[k].at("POSITION"));
      for (size_t i = 0; i < pos.size(); ++i) pos[i] += w[k] * d[i];
    }
    std::vector<std::vector<double>> js, ws;
    for (int set = 0; p.attributes.count("JOINTS_" + std::to_string(set)); ++set) {
      js.push_back(read(p.attributes.at("JOINTS_" + std::to_string(set))));
      ws.push_back(read(p.attributes.at("WEIGHTS_" + std::to_string(set))));
    }
    for (size_t v = 0; v < pos.size() / 3; ++v) {
      RefMat m{};
      if (joints.empty() || js.empty()) {
        m = node_world;
      } else {
        for (size_t set = 0; set < js.size(); ++set)
          for (int c = 0; c < 4; ++c) {
            const double wt = ws[set][4 * v + c];
            const RefMat& j = joints.at(static_cast<size_t>(js[set][4 * v + c]));
            for (int e = 0; e < 16; ++e) m[e] += wt * j[e];
          }
      }
      for (int r = 0; r < 3; ++r) {
        out.push_back(m[r * 4] * pos[3 * v] + m[r * 4 + 1] * pos[3 * v + 1] +
                      m[r * 4 + 2] * pos[3 * v + 2] + m[r * 4 + 3]);
      }
    }
  }
  return out;
}

int ReferenceEvaluator::first_mesh_node() const {
  const int scene = model.defaultScene >= 0 ? model.defaultScene : 0;
  std::vector<int> stack(model.scenes.at(scene).nodes.rbegin(),
                         model.scenes.at(scene).nodes.rend());
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    if (model.nodes[n].mesh >= 0) return n;
    for (auto c = model.nodes[n].children.rbegin(); c != model.nodes[n].children.rend(); ++c)
      stack.push_back(*c);
  }
  return -1;
}

}  // namespace pathkd::test
