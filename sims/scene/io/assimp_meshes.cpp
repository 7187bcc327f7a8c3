#include "sims/scene/io/assimp_meshes.h"

#include <assimp/material.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>

namespace segnav::sim::scene_io {
namespace {

namespace fs = std::filesystem;

// Colour of loaded geometry that carries neither vertex nor material colour.
const Eigen::Vector3f kDefaultGrey{0.7f, 0.7f, 0.7f};

Eigen::Vector3f material_colour(const aiScene& ai, const aiMesh& mesh) {
  if (mesh.mMaterialIndex >= ai.mNumMaterials) return kDefaultGrey;
  const aiMaterial* m = ai.mMaterials[mesh.mMaterialIndex];
  aiColor4D c;
  if (m->Get(AI_MATKEY_BASE_COLOR, c) == AI_SUCCESS ||
      m->Get(AI_MATKEY_COLOR_DIFFUSE, c) == AI_SUCCESS)
    return {c.r, c.g, c.b};
  return kDefaultGrey;
}

}  // namespace

std::string material_name_of(const aiScene& ai, const aiMesh& mesh) {
  if (mesh.mMaterialIndex >= ai.mNumMaterials) return {};
  aiString name;
  if (ai.mMaterials[mesh.mMaterialIndex]->Get(AI_MATKEY_NAME, name) != AI_SUCCESS) return {};
  return name.C_Str();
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

std::string TextureCache::texture_path(const aiMesh& mesh) const {
  if (mesh.mMaterialIndex >= ai_.mNumMaterials) return {};
  const aiMaterial* m = ai_.mMaterials[mesh.mMaterialIndex];
  aiString path;
  if (m->GetTexture(aiTextureType_BASE_COLOR, 0, &path) != AI_SUCCESS &&
      m->GetTexture(aiTextureType_DIFFUSE, 0, &path) != AI_SUCCESS)
    return {};
  return path.C_Str();
}

const cv::Mat& TextureCache::decoded(const std::string& path) {
  auto it = cache_.find(path);
  if (it == cache_.end()) it = cache_.emplace(path, decode(path)).first;
  return it->second;
}

std::string TextureCache::describe(const std::string& path) const {
  if (const aiTexture* tex = ai_.GetEmbeddedTexture(path.c_str()))
    return "embedded texture '" + path + "'" +
           (tex->mHeight == 0 && tex->achFormatHint[0] ? std::string(" (") + tex->achFormatHint + ")" : "");
  return "texture file " + (dir_ / path).string();
}

cv::Mat TextureCache::decode(const std::string& path) const {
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

std::uint32_t sample_rgb8(const cv::Mat& image, float u, float v) {
  u -= std::floor(u);
  v -= std::floor(v);
  const int x = std::clamp(static_cast<int>(u * static_cast<float>(image.cols)), 0, image.cols - 1);
  const int y =
      std::clamp(static_cast<int>((1.0f - v) * static_cast<float>(image.rows)), 0, image.rows - 1);
  const auto& p = image.at<cv::Vec3b>(y, x);
  return (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[1]) << 8) | p[0];
}

std::uint32_t append_vertices(Scene& scene, const aiScene& ai, const MeshRef& ref,
                              const std::vector<Eigen::Vector3f>* colours) {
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

void collect_meshes(const aiScene& ai, const aiNode& node, const aiMatrix4x4& parent,
                    std::vector<MeshRef>& out) {
  const aiMatrix4x4 world = parent * node.mTransformation;
  for (unsigned k = 0; k < node.mNumMeshes; ++k)
    out.push_back({ai.mMeshes[node.mMeshes[k]], world});
  for (unsigned c = 0; c < node.mNumChildren; ++c)
    collect_meshes(ai, *node.mChildren[c], world, out);
}

}  // namespace segnav::sim::scene_io
