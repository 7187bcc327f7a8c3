#include "sims/scene/io/readers.h"

#include <filesystem>
#include <set>
#include <unordered_map>
#include <vector>

#include "sims/core/check.h"
#include "sims/scene/io/assimp_meshes.h"
#include "sims/scene/io/sidecars.h"

namespace segnav::sim::scene_io {

namespace fs = std::filesystem;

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

}  // namespace segnav::sim::scene_io
