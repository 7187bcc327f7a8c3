// Reading assimp data for the readers: material names and colours, base-colour textures, and the
// meshes of the node hierarchy appended to a Scene with their world transforms.
#pragma once

#include <assimp/scene.h>

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "sims/scene/scene.h"

namespace segnav::sim::scene_io {

std::string material_name_of(const aiScene& ai, const aiMesh& mesh);

std::uint32_t to_rgb8(const Eigen::Vector3f& c);
Eigen::Vector3f from_rgb8(std::uint32_t rgb);

// Base-colour textures decoded to 8-bit BGR, once per texture path.
class TextureCache {
 public:
  TextureCache(const aiScene& ai, std::filesystem::path dir) : ai_(ai), dir_(std::move(dir)) {}

  // The base colour (or diffuse) texture path of the mesh's material; empty when it has none.
  std::string texture_path(const aiMesh& mesh) const;

  // The decoded texture of `path`; an empty image when it cannot be decoded.
  const cv::Mat& decoded(const std::string& path);

  // "embedded:<path>" or the file it reads, for messages.
  std::string describe(const std::string& path) const;

 private:
  cv::Mat decode(const std::string& path) const;

  const aiScene& ai_;
  std::filesystem::path dir_;
  std::map<std::string, cv::Mat> cache_;
};

// A decoded BGR image as a scene texture (RGB, top row first).
Texture to_texture(const cv::Mat& bgr, const std::string& source);

// Nearest texel at a texture coordinate in assimp's convention (origin bottom-left, repeat).
std::uint32_t sample_rgb8(const cv::Mat& image, float u, float v);

// One (node, mesh) with the node's world transform.
struct MeshRef {
  const aiMesh* mesh;
  aiMatrix4x4 world;
};

// Appends a mesh's vertices (transformed) and returns the index of its first vertex.
std::uint32_t append_vertices(Scene& scene, const aiScene& ai, const MeshRef& ref,
                              const std::vector<Eigen::Vector3f>* colours = nullptr);

inline bool is_triangle(const aiFace& f) { return f.mNumIndices == 3; }

void collect_meshes(const aiScene& ai, const aiNode& node, const aiMatrix4x4& parent,
                    std::vector<MeshRef>& out);

}  // namespace segnav::sim::scene_io
