#include "sims/scene/io/readers.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <optional>

#include "sims/scene/io/assimp_meshes.h"
#include "sims/scene/io/naming.h"

namespace segnav::sim::scene_io {
namespace {

namespace fs = std::filesystem;

struct PendingInstance {
  Instance instance;
  std::optional<long> segnav_index;  // set when the node name follows segnav's convention
  std::vector<MeshRef> meshes;
};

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
      if (n > 0) {
        // Two appends, because GCC 12 wrongly warns (-Wrestrict) about "_" + std::to_string(n) here.
        p.instance.name += "_";
        p.instance.name += std::to_string(n);
      }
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

}  // namespace

Scene read_generic(const aiScene& ai, const std::string& path,
                   const std::unordered_map<std::string, CategoryId>& sidecar, std::vector<std::string>& warnings) {
  return GenericReader(ai, path, sidecar, warnings).read();
}

}  // namespace segnav::sim::scene_io
