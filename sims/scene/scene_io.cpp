// Scene files in and out through assimp (see scene_io.h for the naming conventions).
//
// Loading walks the node hierarchy itself instead of pre-transforming vertices, because node names
// are where most tools keep object identity ("chair.001"), and pre-transforming would merge them.
// Three readers share the walk: segnav's own GLB (node names carry category, index, name, room),
// HM3D-Semantics (objects are colours listed in a .semantic.txt) and any other file (categories
// from a sidecar mapping or from node/mesh/material names).
#include "sims/scene/scene_io.h"

#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <tuple>
#include <unordered_map>

#include "sims/core/check.h"
#include "sims/scene/scene_orientation.h"

namespace segnav::sim {
namespace {

namespace fs = std::filesystem;

// Colour of loaded geometry that carries neither vertex nor material colour.
const Eigen::Vector3f kDefaultGrey{0.7f, 0.7f, 0.7f};

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Shortest text that parses back to the same float, so names round-trip bit-exactly.
std::string format_float(float v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

std::optional<float> parse_float(std::string_view s) {
  float v = 0;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (res.ec != std::errc() || res.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::optional<long> parse_int(std::string_view s) {
  long v = 0;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (res.ec != std::errc() || res.ptr != s.data() + s.size() || s.empty()) return std::nullopt;
  return v;
}

std::vector<std::string_view> split(std::string_view s, char sep) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  while (true) {
    const auto cut = s.find(sep, start);
    parts.push_back(s.substr(start, cut == std::string_view::npos ? cut : cut - start));
    if (cut == std::string_view::npos) break;
    start = cut + 1;
  }
  return parts;
}

std::optional<Eigen::Vector3f> parse_rgb(std::string_view s) {
  const auto parts = split(s, ',');
  if (parts.size() != 3) return std::nullopt;
  Eigen::Vector3f c;
  for (int k = 0; k < 3; ++k) {
    const auto v = parse_float(parts[static_cast<std::size_t>(k)]);
    if (!v) return std::nullopt;
    c[k] = *v;
  }
  return c;
}

std::string format_rgb(const Eigen::Vector3f& c) {
  return format_float(c.x()) + "," + format_float(c.y()) + "," + format_float(c.z());
}

// ---------------------------------------------------------------------------------------------
// segnav's own naming inside GLB files.

std::string material_name(const Material& m) {
  return "segnav:" + std::to_string(static_cast<int>(m.pattern)) + ":" +
         format_float(m.pattern_scale) + ":" + format_rgb(m.color) + ":" + format_rgb(m.color2);
}

std::optional<Material> parse_material_name(std::string_view name) {
  const auto parts = split(name, ':');
  if (parts.size() != 5 || parts[0] != "segnav") return std::nullopt;
  const auto pattern = parse_int(parts[1]);
  const auto scale = parse_float(parts[2]);
  const auto c1 = parse_rgb(parts[3]);
  const auto c2 = parse_rgb(parts[4]);
  if (!pattern || *pattern < 0 || *pattern > static_cast<int>(Pattern::kGrain) || !scale || !c1 ||
      !c2)
    return std::nullopt;
  Material m;
  m.pattern = static_cast<Pattern>(*pattern);
  m.pattern_scale = *scale;
  m.color = *c1;
  m.color2 = *c2;
  return m;
}

// "light:<kind>:<room>:<x,y,z>:<r,g,b>:<dx,dy,dz>" and "ambient:<value>": a scene's lights as
// nodes without meshes under the root.
std::string light_node_name(const Light& l) {
  return "light:" + std::to_string(static_cast<int>(l.kind)) + ":" + std::to_string(l.room) + ":" +
         format_rgb(l.position) + ":" + format_rgb(l.intensity) + ":" + format_rgb(l.direction);
}

std::optional<Light> parse_light_node_name(std::string_view name) {
  const auto parts = split(name, ':');
  if (parts.size() != 6 || parts[0] != "light") return std::nullopt;
  const auto kind = parse_int(parts[1]);
  const auto room = parse_int(parts[2]);
  const auto position = parse_rgb(parts[3]), intensity = parse_rgb(parts[4]), direction = parse_rgb(parts[5]);
  if (!kind || *kind < 0 || *kind > static_cast<int>(Light::Kind::kWindow) || !room || !position || !intensity ||
      !direction)
    return std::nullopt;
  Light l;
  l.kind = static_cast<Light::Kind>(*kind);
  l.room = *room;
  l.position = *position;
  l.intensity = *intensity;
  l.direction = *direction;
  return l;
}

std::string room_node_name(const Room& r) {
  return std::string("room:") + room_kind_name(r.kind) + ":" + r.name + ":" +
         format_float(r.min_xz.x()) + "," + format_float(r.min_xz.y()) + "," +
         format_float(r.max_xz.x()) + "," + format_float(r.max_xz.y());
}

// "room:<kind>:<name>:<minx>,<minz>,<maxx>,<maxz>"; the name may itself hold ':'.
std::optional<Room> parse_room_node_name(std::string_view s) {
  if (!s.starts_with("room:")) return std::nullopt;
  s.remove_prefix(5);
  const auto kind_end = s.find(':');
  const auto bounds_start = s.rfind(':');
  if (kind_end == std::string_view::npos || bounds_start == kind_end) return std::nullopt;
  Room room;
  bool kind_ok = false;
  for (int k = 0; k < kRoomKindCount; ++k)
    if (s.substr(0, kind_end) == room_kind_name(static_cast<RoomKind>(k))) {
      room.kind = static_cast<RoomKind>(k);
      kind_ok = true;
    }
  const auto bounds = split(s.substr(bounds_start + 1), ',');
  if (!kind_ok || bounds.size() != 4) return std::nullopt;
  std::array<float, 4> v{};
  for (std::size_t k = 0; k < 4; ++k) {
    const auto f = parse_float(bounds[k]);
    if (!f) return std::nullopt;
    v[k] = *f;
  }
  room.name = std::string(s.substr(kind_end + 1, bounds_start - kind_end - 1));
  room.min_xz = {v[0], v[1]};
  room.max_xz = {v[2], v[3]};
  return room;
}

std::string instance_node_name(const Scene& scene, std::size_t index) {
  const Instance& inst = scene.instances[index];
  return std::string(category_info(inst.category).name) + "#" + std::to_string(index) + "|" +
         inst.name;
}

struct SegnavInstanceName {
  CategoryId category;
  long index;
  std::string name;
};

// "<category table name>#<index>|<name>"
std::optional<SegnavInstanceName> parse_instance_node_name(std::string_view s) {
  const auto hash = s.find('#');
  if (hash == std::string_view::npos) return std::nullopt;
  const auto bar = s.find('|', hash);
  if (bar == std::string_view::npos) return std::nullopt;
  const auto category = category_from_table_name(s.substr(0, hash));
  const auto index = parse_int(s.substr(hash + 1, bar - hash - 1));
  if (!category || !index || *index < 0) return std::nullopt;
  return SegnavInstanceName{*category, *index, std::string(s.substr(bar + 1))};
}

// ---------------------------------------------------------------------------------------------
// Inputs next to the scene file.

// The sidecar: {"node, mesh or material name": "category"}; keys match case-insensitively.
std::unordered_map<std::string, CategoryId> read_sidecar(const std::string& file) {
  std::unordered_map<std::string, CategoryId> map;
  if (file.empty()) return map;
  std::ifstream in(file);
  SEGNAV_CHECK(in.good(), file +
                              ": cannot read the categories file; check the path given with "
                              "--categories");
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(file + ": not valid JSON (" + e.what() +
                "); expected an object {\"node, mesh or material name\": \"category\"}");
  }
  SEGNAV_CHECK(json.is_object(), file +
                                     ": expected a JSON object {\"node, mesh or material "
                                     "name\": \"category\"}, got a " +
                                     json.type_name());
  for (const auto& [key, value] : json.items()) {
    SEGNAV_CHECK(value.is_string(), file + ": the value of key \"" + key +
                                        "\" must be a category name string, got a " +
                                        value.type_name());
    const auto id = category_from_name(value.get<std::string>());
    SEGNAV_CHECK(id.has_value(), file + ": key \"" + key + "\" maps to \"" +
                                     value.get<std::string>() +
                                     "\", which is not an mpcat40 category or known alias; use "
                                     "a name of the table such as \"chair\" or \"tv_monitor\"");
    map[lower(key)] = *id;
  }
  return map;
}

struct SemanticObject {
  long id;
  std::string name;
  std::string region;
};

// HM3D-Semantics table: a header line, then `id,HEXCOLOUR,"category name",region`.
std::unordered_map<std::uint32_t, SemanticObject> read_semantic_table(
    const std::string& file, std::vector<std::uint32_t>& order) {
  std::ifstream in(file);
  SEGNAV_CHECK(in.good(), file + ": cannot read the HM3D semantic table");
  std::unordered_map<std::uint32_t, SemanticObject> table;
  std::string line;
  int line_number = 0;
  const auto bad = [&](const std::string& what) {
    return Error(file + ":" + std::to_string(line_number) + ": " + what +
                 "; expected id,HEXCOLOUR,\"category name\",region (e.g. 1,A2C8F0,\"couch\",3)");
  };
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line_number == 1 || line.find_first_not_of(" \t") == std::string::npos) continue;
    const auto c1 = line.find(',');
    const auto c2 = c1 == std::string::npos ? c1 : line.find(',', c1 + 1);
    if (c2 == std::string::npos) throw bad("too few fields");
    const auto id = parse_int(std::string_view(line).substr(0, c1));
    if (!id) throw bad("the id '" + line.substr(0, c1) + "' is not an integer");
    const std::string hex = line.substr(c1 + 1, c2 - c1 - 1);
    std::uint32_t rgb = 0;
    const auto res = std::from_chars(hex.data(), hex.data() + hex.size(), rgb, 16);
    if (hex.size() != 6 || res.ec != std::errc() || res.ptr != hex.data() + hex.size())
      throw bad("the colour '" + hex + "' is not 6 hex digits");
    std::string name;
    std::size_t rest = c2 + 1;
    if (rest < line.size() && line[rest] == '"') {
      const auto close = line.find('"', rest + 1);
      if (close == std::string::npos) throw bad("unterminated quoted category name");
      name = line.substr(rest + 1, close - rest - 1);
      rest = close + 1;
      if (rest < line.size() && line[rest] != ',') throw bad("text after the quoted name");
    } else {
      const auto comma = line.find(',', rest);
      name = line.substr(rest, comma == std::string::npos ? comma : comma - rest);
      rest = comma;
    }
    if (rest == std::string::npos || rest >= line.size()) throw bad("missing the region field");
    SEGNAV_CHECK(!table.count(rgb), file + ":" + std::to_string(line_number) + ": colour " + hex +
                                        " is listed twice; each object needs its own colour");
    table[rgb] = SemanticObject{*id, name, line.substr(rest + 1)};
    order.push_back(rgb);
  }
  return table;
}

// ---------------------------------------------------------------------------------------------
// Reading assimp data.

std::string material_name_of(const aiScene& ai, const aiMesh& mesh) {
  if (mesh.mMaterialIndex >= ai.mNumMaterials) return {};
  aiString name;
  if (ai.mMaterials[mesh.mMaterialIndex]->Get(AI_MATKEY_NAME, name) != AI_SUCCESS) return {};
  return name.C_Str();
}

Eigen::Vector3f material_colour(const aiScene& ai, const aiMesh& mesh) {
  if (mesh.mMaterialIndex >= ai.mNumMaterials) return kDefaultGrey;
  const aiMaterial* m = ai.mMaterials[mesh.mMaterialIndex];
  aiColor4D c;
  if (m->Get(AI_MATKEY_BASE_COLOR, c) == AI_SUCCESS ||
      m->Get(AI_MATKEY_COLOR_DIFFUSE, c) == AI_SUCCESS)
    return {c.r, c.g, c.b};
  return kDefaultGrey;
}

std::uint32_t to_rgb8(const Eigen::Vector3f& c) {
  std::uint32_t key = 0;
  for (int k = 0; k < 3; ++k) {
    const float v = std::clamp(c[k], 0.0f, 1.0f);
    key = (key << 8) | static_cast<std::uint32_t>(std::lround(v * 255.0f));
  }
  return key;
}

Eigen::Vector3f from_rgb8(std::uint32_t rgb) {
  return {static_cast<float>((rgb >> 16) & 0xFF) / 255.0f,
          static_cast<float>((rgb >> 8) & 0xFF) / 255.0f, static_cast<float>(rgb & 0xFF) / 255.0f};
}

// Base-colour textures decoded to 8-bit BGR, once per texture path.
class TextureCache {
 public:
  TextureCache(const aiScene& ai, fs::path dir) : ai_(ai), dir_(std::move(dir)) {}

  // The base colour (or diffuse) texture path of the mesh's material; empty when it has none.
  std::string texture_path(const aiMesh& mesh) const {
    if (mesh.mMaterialIndex >= ai_.mNumMaterials) return {};
    const aiMaterial* m = ai_.mMaterials[mesh.mMaterialIndex];
    aiString path;
    if (m->GetTexture(aiTextureType_BASE_COLOR, 0, &path) != AI_SUCCESS &&
        m->GetTexture(aiTextureType_DIFFUSE, 0, &path) != AI_SUCCESS)
      return {};
    return path.C_Str();
  }

  // The decoded texture of `path`; an empty image when it cannot be decoded.
  const cv::Mat& decoded(const std::string& path) {
    auto it = cache_.find(path);
    if (it == cache_.end()) it = cache_.emplace(path, decode(path)).first;
    return it->second;
  }

  // "embedded:<path>" or the file it reads, for messages.
  std::string describe(const std::string& path) const {
    if (const aiTexture* tex = ai_.GetEmbeddedTexture(path.c_str()))
      return "embedded texture '" + path + "'" +
             (tex->mHeight == 0 && tex->achFormatHint[0] ? std::string(" (") + tex->achFormatHint + ")" : "");
    return "texture file " + (dir_ / path).string();
  }

 private:
  cv::Mat decode(const std::string& path) const {
    cv::Mat image;
    if (const aiTexture* tex = ai_.GetEmbeddedTexture(path.c_str())) {
      if (tex->mHeight == 0) {
        const cv::Mat bytes(1, static_cast<int>(tex->mWidth), CV_8UC1,
                            const_cast<aiTexel*>(tex->pcData));
        image = cv::imdecode(bytes, cv::IMREAD_COLOR);
      } else {
        // aiTexel is laid out b, g, r, a.
        const cv::Mat bgra(static_cast<int>(tex->mHeight), static_cast<int>(tex->mWidth), CV_8UC4,
                           const_cast<aiTexel*>(tex->pcData));
        image.create(bgra.rows, bgra.cols, CV_8UC3);
        const int from_to[] = {0, 0, 1, 1, 2, 2};
        cv::mixChannels(&bgra, 1, &image, 1, from_to, 3);
      }
    } else {
      std::error_code ec;
      if (fs::is_regular_file(dir_ / path, ec)) image = cv::imread((dir_ / path).string(), cv::IMREAD_COLOR);
    }
    return image;
  }

  const aiScene& ai_;
  fs::path dir_;
  std::map<std::string, cv::Mat> cache_;
};

// A decoded BGR image as a scene texture (RGB, top row first).
Texture to_texture(const cv::Mat& bgr, const std::string& source) {
  Texture t;
  t.source = source;
  t.width = bgr.cols;
  t.height = bgr.rows;
  t.rgb.resize(3 * static_cast<std::size_t>(bgr.cols) * static_cast<std::size_t>(bgr.rows));
  std::size_t k = 0;
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      const auto& p = bgr.at<cv::Vec3b>(y, x);
      t.rgb[k++] = p[2];
      t.rgb[k++] = p[1];
      t.rgb[k++] = p[0];
    }
  return t;
}

// Nearest texel at a texture coordinate in assimp's convention (origin bottom-left, repeat).
std::uint32_t sample_rgb8(const cv::Mat& image, float u, float v) {
  u -= std::floor(u);
  v -= std::floor(v);
  const int x = std::clamp(static_cast<int>(u * static_cast<float>(image.cols)), 0, image.cols - 1);
  const int y =
      std::clamp(static_cast<int>((1.0f - v) * static_cast<float>(image.rows)), 0, image.rows - 1);
  const auto& p = image.at<cv::Vec3b>(y, x);
  return (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[1]) << 8) | p[0];
}

// One (node, mesh) with the node's world transform.
struct MeshRef {
  const aiMesh* mesh;
  aiMatrix4x4 world;
};

struct PendingInstance {
  Instance instance;
  std::optional<long> segnav_index;  // set when the node name follows segnav's convention
  std::vector<MeshRef> meshes;
};

// Appends a mesh's vertices (transformed) and returns the index of its first vertex.
std::uint32_t append_vertices(Scene& scene, const aiScene& ai, const MeshRef& ref,
                              const std::vector<Eigen::Vector3f>* colours = nullptr) {
  const aiMesh& mesh = *ref.mesh;
  const auto base = static_cast<std::uint32_t>(scene.positions.size());
  // An identity world transform is skipped so that coordinates stay bit-exact.
  const bool identity = ref.world == aiMatrix4x4();
  const Eigen::Vector3f flat = material_colour(ai, mesh);
  for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
    const aiVector3D p = identity ? mesh.mVertices[v] : ref.world * mesh.mVertices[v];
    scene.positions.emplace_back(p.x, p.y, p.z);
    if (colours) {
      scene.colors.push_back((*colours)[v]);
    } else if (mesh.HasVertexColors(0)) {
      const aiColor4D& c = mesh.mColors[0][v];
      scene.colors.emplace_back(c.r, c.g, c.b);
    } else {
      scene.colors.push_back(flat);
    }
  }
  return base;
}

bool is_triangle(const aiFace& f) { return f.mNumIndices == 3; }

void collect_meshes(const aiScene& ai, const aiNode& node, const aiMatrix4x4& parent,
                    std::vector<MeshRef>& out) {
  const aiMatrix4x4 world = parent * node.mTransformation;
  for (unsigned k = 0; k < node.mNumMeshes; ++k)
    out.push_back({ai.mMeshes[node.mMeshes[k]], world});
  for (unsigned c = 0; c < node.mNumChildren; ++c)
    collect_meshes(ai, *node.mChildren[c], world, out);
}

// ---------------------------------------------------------------------------------------------
// Readers.

class GenericReader {
 public:
  GenericReader(const aiScene& ai, const std::string& path,
                const std::unordered_map<std::string, CategoryId>& sidecar, std::vector<std::string>& warnings)
      : ai_(ai), path_(path), sidecar_(sidecar), stem_(lower(fs::path(path).stem().string())),
        textures_(ai, fs::path(path).parent_path()), warnings_(warnings) {}

  Scene read() {
    Scene scene;
    std::vector<std::string> ancestors;
    walk(*ai_.mRootNode, aiMatrix4x4(), -1, ancestors, scene);
    const bool segnav = !pending_.empty() &&
                        std::all_of(pending_.begin(), pending_.end(), [](const PendingInstance& p) {
                          return p.segnav_index.has_value();
                        });
    if (segnav) {
      std::stable_sort(pending_.begin(), pending_.end(), [](const auto& a, const auto& b) {
        return *a.segnav_index < *b.segnav_index;
      });
      scene.name = ai_.mRootNode->mName.C_Str();
    } else {
      scene.name = fs::path(path_).stem().string();
      make_names_unique();
    }
    for (auto& p : pending_) {
      const int index = scene.add_instance(std::move(p.instance));
      for (const auto& ref : p.meshes) {
        const std::uint32_t base = append_vertices(scene, ai_, ref);
        const int texture = texture_of(*ref.mesh, scene);
        for (unsigned v = 0; v < ref.mesh->mNumVertices; ++v)
          scene.uvs.push_back(texture >= 0 ? Eigen::Vector2f(ref.mesh->mTextureCoords[0][v].x,
                                                             ref.mesh->mTextureCoords[0][v].y)
                                           : Eigen::Vector2f::Zero());
        for (unsigned f = 0; f < ref.mesh->mNumFaces; ++f) {
          const aiFace& face = ref.mesh->mFaces[f];
          if (!is_triangle(face)) continue;  // points and lines have no surface to render
          scene.triangles.push_back(
              {base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]});
          scene.triangle_instance.push_back(index);
          scene.triangle_texture.push_back(texture);
        }
      }
    }
    if (scene.textures.empty()) {
      scene.uvs.clear();
      scene.triangle_texture.clear();
    }
    return scene;
  }

 private:
  std::optional<CategoryId> from_sidecar(const std::vector<std::string>& names) const {
    for (const auto& n : names) {
      if (n.empty()) continue;
      const auto it = sidecar_.find(lower(n));
      if (it != sidecar_.end()) return it->second;
    }
    return std::nullopt;
  }

  void walk(const aiNode& node, const aiMatrix4x4& parent, int room,
            std::vector<std::string>& ancestors, Scene& scene) {
    const aiMatrix4x4 world = parent * node.mTransformation;
    const std::string name = node.mName.C_Str();
    if (auto l = parse_light_node_name(name)) {
      scene.lights.push_back(*l);
      return;
    }
    if (name.starts_with("ambient:")) {
      if (auto a = parse_float(std::string_view(name).substr(8))) scene.ambient = *a;
      return;
    }
    if (auto r = parse_room_node_name(name)) {
      scene.rooms.push_back(*r);
      room = static_cast<int>(scene.rooms.size()) - 1;
    }
    if (auto s = parse_instance_node_name(name)) {
      add_segnav(node, world, room, *s);
    } else {
      for (unsigned k = 0; k < node.mNumMeshes; ++k)
        add_generic(node, MeshRef{ai_.mMeshes[node.mMeshes[k]], world}, room, ancestors);
    }
    if (&node != ai_.mRootNode) ancestors.push_back(name);
    for (unsigned c = 0; c < node.mNumChildren; ++c)
      walk(*node.mChildren[c], world, room, ancestors, scene);
    if (&node != ai_.mRootNode) ancestors.pop_back();
  }

  void add_segnav(const aiNode& node, const aiMatrix4x4& world, int room,
                  const SegnavInstanceName& s) {
    PendingInstance p;
    p.segnav_index = s.index;
    p.instance.name = s.name;
    p.instance.category = s.category;
    p.instance.room = room;
    std::optional<Material> material;
    std::vector<std::string> names = {node.mName.C_Str(), s.name};
    for (unsigned k = 0; k < node.mNumMeshes; ++k) {
      const aiMesh* mesh = ai_.mMeshes[node.mMeshes[k]];
      p.meshes.push_back({mesh, world});
      const std::string mat = material_name_of(ai_, *mesh);
      if (!material) material = parse_material_name(mat);
      names.push_back(mesh->mName.C_Str());
      names.push_back(mat);
    }
    // An instance without triangles has no mesh, hence no material: assimp's glTF importer drops
    // unreferenced materials and its exporter writes no node extras, so it comes back white.
    if (material) {
      p.instance.material = *material;
    } else {
      p.instance.material.color = Eigen::Vector3f::Ones();
    }
    if (auto id = from_sidecar(names)) p.instance.category = *id;
    pending_.push_back(std::move(p));
  }

  void add_generic(const aiNode& node, const MeshRef& ref, int room,
                   const std::vector<std::string>& ancestors) {
    const std::string node_name = node.mName.C_Str();
    const std::string mesh_name = ref.mesh->mName.C_Str();
    const std::string mat_name = material_name_of(ai_, *ref.mesh);
    PendingInstance p;
    p.instance.name = node_name.empty() ? mesh_name : node_name;
    if (node.mNumMeshes > 1 && !mesh_name.empty() && mesh_name != node_name)
      p.instance.name += "/" + mesh_name;
    if (p.instance.name.empty()) p.instance.name = "object";
    p.instance.room = room;
    // Loaded colours live in the vertices; the material only modulates.
    p.instance.material.color = Eigen::Vector3f::Ones();
    p.meshes.push_back(ref);
    std::optional<CategoryId> id = from_sidecar({node_name, mesh_name, mat_name, stem_});
    for (const std::string& n : {node_name, mesh_name, mat_name})
      if (!id) id = category_from_name(n);
    // A part ("legs") inherits the category of the object node above it ("chair_2").
    for (auto it = ancestors.rbegin(); !id && it != ancestors.rend(); ++it) {
      if (auto s = parse_instance_node_name(*it))
        id = s->category;
      else if (!parse_room_node_name(*it))
        id = category_from_name(*it);
    }
    p.instance.category = id.value_or(category::kUnlabeled);
    pending_.push_back(std::move(p));
  }

  // The scene texture index of the mesh's base-colour texture, -1 when it has none (or no texture
  // coordinates), or it cannot be decoded (warned once per texture).
  int texture_of(const aiMesh& mesh, Scene& scene) {
    if (!mesh.HasTextureCoords(0)) return -1;
    const std::string path = textures_.texture_path(mesh);
    if (path.empty()) return -1;
    const auto known = texture_index_.find(path);
    if (known != texture_index_.end()) return known->second;
    const cv::Mat& image = textures_.decoded(path);
    int index = -1;
    if (image.empty()) {
      warnings_.push_back(path_ + ": cannot decode the " + textures_.describe(path) +
                          " (PNG and JPEG are supported, KTX2/Basis are not); its surfaces use the material colour");
    } else {
      index = static_cast<int>(scene.textures.size());
      scene.textures.push_back(to_texture(image, textures_.describe(path)));
    }
    texture_index_[path] = index;
    return index;
  }

  void make_names_unique() {
    std::map<std::string, int> seen;
    for (auto& p : pending_) {
      const int n = seen[p.instance.name]++;
      if (n > 0) p.instance.name += "_" + std::to_string(n);
    }
  }

  const aiScene& ai_;
  const std::string& path_;
  const std::unordered_map<std::string, CategoryId>& sidecar_;
  std::string stem_;
  std::vector<PendingInstance> pending_;
  TextureCache textures_;
  std::map<std::string, int> texture_index_;
  std::vector<std::string>& warnings_;
};

// HM3D-Semantics: every object is a colour of the semantic texture (or of the vertices).
Scene read_hm3d(const aiScene& ai, const std::string& path, const std::string& table_file) {
  std::vector<std::uint32_t> order;
  const auto table = read_semantic_table(table_file, order);
  std::vector<MeshRef> meshes;
  collect_meshes(ai, *ai.mRootNode, aiMatrix4x4(), meshes);
  TextureCache textures(ai, fs::path(path).parent_path());

  Scene scene;
  scene.name = fs::path(path).stem().stem().string();
  std::vector<std::uint32_t> triangle_colour;
  for (const auto& ref : meshes) {
    const aiMesh& mesh = *ref.mesh;
    const cv::Mat* texture = nullptr;
    if (!mesh.HasVertexColors(0) && mesh.HasTextureCoords(0)) {
      const std::string texture_path = textures.texture_path(mesh);
      if (!texture_path.empty()) {
        texture = &textures.decoded(texture_path);
        SEGNAV_CHECK(!texture->empty(), path + ": cannot decode the semantic " + textures.describe(texture_path) +
                                            "; HM3D semantic meshes need their colour texture (PNG or JPEG, "
                                            "embedded or next to the file)");
      }
    }
    std::vector<Eigen::Vector3f> vertex_colours;
    if (texture) {
      vertex_colours.reserve(mesh.mNumVertices);
      for (unsigned v = 0; v < mesh.mNumVertices; ++v)
        vertex_colours.push_back(from_rgb8(
            sample_rgb8(*texture, mesh.mTextureCoords[0][v].x, mesh.mTextureCoords[0][v].y)));
    }
    const std::uint32_t base = append_vertices(scene, ai, ref, texture ? &vertex_colours : nullptr);
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (!is_triangle(face)) continue;
      std::uint32_t key = 0;
      if (texture) {
        // The centroid, because texels along a triangle's edges may belong to the neighbour.
        aiVector3D uv(0, 0, 0);
        for (int k = 0; k < 3; ++k) uv += mesh.mTextureCoords[0][face.mIndices[k]];
        key = sample_rgb8(*texture, uv.x / 3.0f, uv.y / 3.0f);
      } else {
        // Majority of the corners: a triangle on an object boundary may have one stray corner.
        std::array<std::uint32_t, 3> c{};
        for (int k = 0; k < 3; ++k)
          c[static_cast<std::size_t>(k)] = to_rgb8(scene.colors[base + face.mIndices[k]]);
        key = (c[1] == c[2]) ? c[1] : c[0];
      }
      scene.triangles.push_back(
          {base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]});
      triangle_colour.push_back(key);
    }
  }

  // Instances in table order, then one for colours the table does not list.
  std::set<std::uint32_t> present(triangle_colour.begin(), triangle_colour.end());
  std::unordered_map<std::uint32_t, int> instance_of;
  for (std::uint32_t rgb : order) {
    if (!present.count(rgb)) continue;
    const SemanticObject& obj = table.at(rgb);
    Instance inst;
    inst.name = "region_" + obj.region + "/" + obj.name + "_" + std::to_string(obj.id);
    inst.category = category_from_name(obj.name).value_or(category::kUnlabeled);
    inst.material.color = Eigen::Vector3f::Ones();
    instance_of[rgb] = scene.add_instance(std::move(inst));
  }
  int unlabeled = -1;
  for (std::uint32_t rgb : triangle_colour) {
    const auto it = instance_of.find(rgb);
    if (it != instance_of.end()) {
      scene.triangle_instance.push_back(it->second);
      continue;
    }
    if (unlabeled < 0) {
      Instance inst;
      inst.name = "unlabeled";
      inst.category = category::kUnlabeled;
      inst.material.color = Eigen::Vector3f::Ones();
      unlabeled = scene.add_instance(std::move(inst));
    }
    scene.triangle_instance.push_back(unlabeled);
  }
  return scene;
}

}  // namespace

Scene load_scene(const std::string& path, const LoadOptions& options, LoadReport* report) {
  std::error_code ec;
  SEGNAV_CHECK(fs::is_regular_file(path, ec),
               path +
                   ": no such file; check the path (relative paths start at the working "
                   "directory " +
                   fs::current_path(ec).string() + ")");
  // Read the sidecar and the orientation first: a bad config is cheaper to report than a large
  // mesh is to import.
  std::string categories_file = options.categories_file;
  if (categories_file.empty()) {
    const fs::path beside = fs::path(path).parent_path() /
                            (fs::path(path).filename().string().substr(0, fs::path(path).filename().string().find('.')) +
                             ".categories.json");
    if (fs::is_regular_file(beside, ec)) categories_file = beside.string();
  }
  const auto sidecar = read_sidecar(categories_file);
  const Orientation orientation = scene_orientation(path, options.up, options.front, options.stage_config);

  Assimp::Importer importer;
  // JoinIdenticalVertices works within a mesh, so instances (one per node and mesh) stay apart.
  const aiScene* ai =
      importer.ReadFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices);
  SEGNAV_CHECK(ai != nullptr && ai->mRootNode != nullptr,
               path + ": cannot read the scene (assimp: " + importer.GetErrorString() +
                   "); check that the file is complete and in a format assimp reads "
                   "(OBJ, PLY, glTF/GLB, FBX, ...)");

  Scene scene;
  const std::string lower_path = lower(path);
  const std::string table_file =
      ends_with(lower_path, ".semantic.glb") ? path.substr(0, path.size() - 4) + ".txt" : "";
  std::vector<std::string> warnings;
  if (!table_file.empty() && fs::is_regular_file(table_file, ec)) {
    scene = read_hm3d(*ai, path, table_file);
  } else {
    scene = GenericReader(*ai, path, sidecar, warnings).read();
  }
  scene.validate(path);
  apply_orientation(scene, orientation);
  for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  if (report) {
    report->orientation = orientation.describe();
    report->categories_file = categories_file;
    report->textured_triangles = static_cast<int>(
        std::count_if(scene.triangle_texture.begin(), scene.triangle_texture.end(), [](auto t) { return t >= 0; }));
    report->warnings = std::move(warnings);
  }
  return scene;
}

void export_glb(const Scene& scene, const std::string& path) {
  SEGNAV_CHECK(scene.colors.size() == scene.positions.size() &&
                   scene.triangle_instance.size() == scene.triangles.size(),
               path + ": cannot export an inconsistent scene (" +
                   std::to_string(scene.positions.size()) + " vertices, " +
                   std::to_string(scene.colors.size()) + " colours, " +
                   std::to_string(scene.triangles.size()) + " triangles, " +
                   std::to_string(scene.triangle_instance.size()) + " triangle instance ids)");
  const std::size_t n = scene.instances.size();
  std::vector<std::vector<std::size_t>> tris(n);
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const auto i = scene.triangle_instance[t];
    SEGNAV_CHECK(i >= 0 && static_cast<std::size_t>(i) < n,
                 path + ": triangle " + std::to_string(t) + " refers to instance " +
                     std::to_string(i) + " of " + std::to_string(n));
    tris[static_cast<std::size_t>(i)].push_back(t);
  }

  aiScene ai;  // owns and frees everything attached below
  ai.mRootNode = new aiNode(scene.name.empty() ? std::string("segnav_scene") : scene.name);

  // Textures, embedded as PNG ("*<index>" in a material's texture path).
  if (!scene.textures.empty()) {
    ai.mNumTextures = static_cast<unsigned>(scene.textures.size());
    ai.mTextures = new aiTexture*[ai.mNumTextures];
    for (std::size_t k = 0; k < scene.textures.size(); ++k) {
      const Texture& t = scene.textures[k];
      cv::Mat rgb(t.height, t.width, CV_8UC3, const_cast<std::uint8_t*>(t.rgb.data())), bgr;
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      std::vector<std::uint8_t> png;
      SEGNAV_CHECK(cv::imencode(".png", bgr, png), path + ": cannot encode texture " + t.source + " as PNG");
      auto* tex = new aiTexture();
      tex->mWidth = static_cast<unsigned>(png.size());
      tex->mHeight = 0;
      std::snprintf(tex->achFormatHint, sizeof tex->achFormatHint, "png");
      tex->pcData = new aiTexel[(png.size() + sizeof(aiTexel) - 1) / sizeof(aiTexel)];
      std::memcpy(tex->pcData, png.data(), png.size());
      tex->mFilename.Set(t.source);
      ai.mTextures[k] = tex;
    }
  }

  // One mesh, with its own material, per instance, texture and vertex colour; a node per
  // instance holds its meshes. The colour splits meshes because assimp's glTF exporter joins
  // vertices that share position and texture coordinates whatever their colours (the corners of
  // two floor tiles of different greys would come back one grey).
  struct Group {
    std::size_t instance;
    std::int32_t texture;
    std::vector<std::size_t> triangles;
  };
  std::vector<Group> groups;
  for (std::size_t i = 0; i < n; ++i) {
    std::map<std::tuple<std::int32_t, float, float, float>, std::size_t> by_key;
    for (std::size_t t : tris[i]) {
      const std::int32_t tex = scene.texture_of(t);
      const Eigen::Vector3f& c = scene.colors[scene.triangles[t][0]];
      auto [it, fresh] = by_key.emplace(std::make_tuple(tex, c.x(), c.y(), c.z()), groups.size());
      if (fresh) groups.push_back({i, tex, {}});
      groups[it->second].triangles.push_back(t);
    }
  }
  ai.mNumMaterials = static_cast<unsigned>(std::max<std::size_t>(groups.size(), 1));
  ai.mMaterials = new aiMaterial*[ai.mNumMaterials];
  for (unsigned m = 0; m < ai.mNumMaterials; ++m) {
    const Material mat = m < groups.size() ? scene.instances[groups[m].instance].material : Material{};
    auto* am = new aiMaterial();
    const aiString name(material_name(mat));
    am->AddProperty(&name, AI_MATKEY_NAME);
    const aiColor4D colour(mat.color.x(), mat.color.y(), mat.color.z(), 1.0f);
    am->AddProperty(&colour, 1, AI_MATKEY_BASE_COLOR);
    am->AddProperty(&colour, 1, AI_MATKEY_COLOR_DIFFUSE);
    // Matte, like the renderer's Lambertian shading, so other viewers show the same look.
    const float metallic = 0.0f, roughness = 1.0f;
    am->AddProperty(&metallic, 1, AI_MATKEY_METALLIC_FACTOR);
    am->AddProperty(&roughness, 1, AI_MATKEY_ROUGHNESS_FACTOR);
    if (m < groups.size() && groups[m].texture >= 0) {
      const aiString texture("*" + std::to_string(groups[m].texture));
      am->AddProperty(&texture, AI_MATKEY_TEXTURE(aiTextureType_BASE_COLOR, 0));
      am->AddProperty(&texture, AI_MATKEY_TEXTURE(aiTextureType_DIFFUSE, 0));
    }
    ai.mMaterials[m] = am;
  }

  std::vector<aiMesh*> meshes;
  std::vector<aiNode*> instance_nodes(n, nullptr);
  std::vector<std::vector<unsigned>> node_meshes(n);
  for (std::size_t i = 0; i < n; ++i) instance_nodes[i] = new aiNode(instance_node_name(scene, i));
  // A node without a mesh keeps an instance without triangles in the file.
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const Group& group = groups[g];
    auto* mesh = new aiMesh();
    mesh->mName.Set(instance_node_name(scene, group.instance));
    mesh->mMaterialIndex = static_cast<unsigned>(g);
    mesh->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
    std::unordered_map<std::uint32_t, unsigned> local;  // shared vertices stay shared
    std::vector<std::uint32_t> globals;
    for (std::size_t t : group.triangles)
      for (auto v : scene.triangles[t])
        if (local.emplace(v, static_cast<unsigned>(globals.size())).second) globals.push_back(v);
    mesh->mNumVertices = static_cast<unsigned>(globals.size());
    mesh->mVertices = new aiVector3D[globals.size()];
    mesh->mColors[0] = new aiColor4D[globals.size()];
    if (group.texture >= 0) {
      mesh->mTextureCoords[0] = new aiVector3D[globals.size()];
      mesh->mNumUVComponents[0] = 2;
    }
    for (std::size_t k = 0; k < globals.size(); ++k) {
      const auto& p = scene.positions[globals[k]];
      const auto& c = scene.colors[globals[k]];
      mesh->mVertices[k] = aiVector3D(p.x(), p.y(), p.z());
      mesh->mColors[0][k] = aiColor4D(c.x(), c.y(), c.z(), 1.0f);
      if (group.texture >= 0) mesh->mTextureCoords[0][k] = aiVector3D(scene.uvs[globals[k]].x(), scene.uvs[globals[k]].y(), 0);
    }
    mesh->mNumFaces = static_cast<unsigned>(group.triangles.size());
    mesh->mFaces = new aiFace[group.triangles.size()];
    for (std::size_t f = 0; f < group.triangles.size(); ++f) {
      aiFace& face = mesh->mFaces[f];
      face.mNumIndices = 3;
      face.mIndices = new unsigned[3];
      for (int k = 0; k < 3; ++k)
        face.mIndices[k] = local.at(scene.triangles[group.triangles[f]][static_cast<std::size_t>(k)]);
    }
    node_meshes[group.instance].push_back(static_cast<unsigned>(meshes.size()));
    meshes.push_back(mesh);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (node_meshes[i].empty()) continue;
    instance_nodes[i]->mNumMeshes = static_cast<unsigned>(node_meshes[i].size());
    instance_nodes[i]->mMeshes = new unsigned[node_meshes[i].size()];
    std::copy(node_meshes[i].begin(), node_meshes[i].end(), instance_nodes[i]->mMeshes);
  }
  ai.mNumMeshes = static_cast<unsigned>(meshes.size());
  if (!meshes.empty()) {
    ai.mMeshes = new aiMesh*[meshes.size()];
    std::copy(meshes.begin(), meshes.end(), ai.mMeshes);
  }

  // Hierarchy: root -> rooms (in room order) -> their instances; instances without a room
  // hang under the root after the rooms.
  std::vector<aiNode*> room_nodes;
  std::vector<std::vector<aiNode*>> room_children(scene.rooms.size());
  std::vector<aiNode*> root_children;
  for (const auto& room : scene.rooms) room_nodes.push_back(new aiNode(room_node_name(room)));
  for (std::size_t i = 0; i < n; ++i) {
    const int r = scene.instances[i].room;
    if (r >= 0 && static_cast<std::size_t>(r) < scene.rooms.size())
      room_children[static_cast<std::size_t>(r)].push_back(instance_nodes[i]);
    else
      root_children.push_back(instance_nodes[i]);
  }
  const auto attach = [](aiNode* parent, const std::vector<aiNode*>& children) {
    if (children.empty()) return;
    parent->mNumChildren = static_cast<unsigned>(children.size());
    parent->mChildren = new aiNode*[children.size()];
    for (std::size_t k = 0; k < children.size(); ++k) {
      parent->mChildren[k] = children[k];
      children[k]->mParent = parent;
    }
  };
  for (std::size_t r = 0; r < room_nodes.size(); ++r) attach(room_nodes[r], room_children[r]);
  std::vector<aiNode*> top = room_nodes;
  top.insert(top.end(), root_children.begin(), root_children.end());
  for (const auto& light : scene.lights) top.push_back(new aiNode(light_node_name(light)));
  if (!scene.lights.empty()) top.push_back(new aiNode("ambient:" + format_float(scene.ambient)));
  attach(ai.mRootNode, top);

  Assimp::Exporter exporter;
  if (exporter.Export(&ai, "glb2", path) != AI_SUCCESS)
    throw Error(path + ": cannot write the GLB (assimp: " + exporter.GetErrorString() +
                "); check that the folder exists and is writable");
}

}  // namespace segnav::sim
