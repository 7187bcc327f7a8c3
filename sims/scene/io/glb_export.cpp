#include "sims/scene/scene_io.h"

#include <assimp/material.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Exporter.hpp>
#include <cstdio>
#include <cstring>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <tuple>
#include <unordered_map>

#include "sims/core/check.h"
#include "sims/scene/io/naming.h"

namespace segnav::sim {
namespace {

// One mesh, with its own material, per instance, texture and vertex colour; a node per
// instance holds its meshes. The colour splits meshes because assimp's glTF exporter joins
// vertices that share position and texture coordinates whatever their colours (the corners of
// two floor tiles of different greys would come back one grey).
struct Group {
  std::size_t instance;
  std::int32_t texture;
  std::vector<std::size_t> triangles;
};

// The triangles of each instance, in scene order.
std::vector<std::vector<std::size_t>> triangles_by_instance(const Scene& scene, const std::string& path) {
  const std::size_t n = scene.instances.size();
  std::vector<std::vector<std::size_t>> tris(n);
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const auto i = scene.triangle_instance[t];
    SEGNAV_CHECK(i >= 0 && static_cast<std::size_t>(i) < n,
                 path + ": triangle " + std::to_string(t) + " refers to instance " +
                     std::to_string(i) + " of " + std::to_string(n));
    tris[static_cast<std::size_t>(i)].push_back(t);
  }
  return tris;
}

// Textures, embedded as PNG ("*<index>" in a material's texture path).
void add_textures(aiScene& ai, const Scene& scene, const std::string& path) {
  if (scene.textures.empty()) return;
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

std::vector<Group> group_triangles(const Scene& scene, const std::vector<std::vector<std::size_t>>& tris) {
  std::vector<Group> groups;
  for (std::size_t i = 0; i < tris.size(); ++i) {
    std::map<std::tuple<std::int32_t, float, float, float>, std::size_t> by_key;
    for (std::size_t t : tris[i]) {
      const std::int32_t tex = scene.texture_of(t);
      const Eigen::Vector3f& c = scene.colors[scene.triangles[t][0]];
      auto [it, fresh] = by_key.emplace(std::make_tuple(tex, c.x(), c.y(), c.z()), groups.size());
      if (fresh) groups.push_back({i, tex, {}});
      groups[it->second].triangles.push_back(t);
    }
  }
  return groups;
}

// Material m belongs to group m; a scene without triangles still gets one default material.
void add_materials(aiScene& ai, const Scene& scene, const std::vector<Group>& groups) {
  ai.mNumMaterials = static_cast<unsigned>(std::max<std::size_t>(groups.size(), 1));
  ai.mMaterials = new aiMaterial*[ai.mNumMaterials];
  for (unsigned m = 0; m < ai.mNumMaterials; ++m) {
    const Material mat = m < groups.size() ? scene.instances[groups[m].instance].material : Material{};
    auto* am = new aiMaterial();
    const aiString name(scene_io::material_name(mat));
    am->AddProperty(&name, AI_MATKEY_NAME);
    const aiColor4D colour(mat.color.x(), mat.color.y(), mat.color.z(), 1.0f);
    am->AddProperty(&colour, 1, AI_MATKEY_BASE_COLOR);
    am->AddProperty(&colour, 1, AI_MATKEY_COLOR_DIFFUSE);
    // Matte, like the renderer's Lambertian shading, so other viewers show the same look.
    const float metallic = 0.0f, roughness = 1.0f;
    am->AddProperty(&metallic, 1, AI_MATKEY_METALLIC_FACTOR);
    am->AddProperty(&roughness, 1, AI_MATKEY_ROUGHNESS_FACTOR);
    if (m < groups.size() && groups[m].texture >= 0) {
      // Two appends, because GCC 12 wrongly warns (-Wrestrict) about "*" + std::to_string(...) here.
      std::string embedded = "*";
      embedded += std::to_string(groups[m].texture);
      const aiString texture(embedded);
      am->AddProperty(&texture, AI_MATKEY_TEXTURE(aiTextureType_BASE_COLOR, 0));
      am->AddProperty(&texture, AI_MATKEY_TEXTURE(aiTextureType_DIFFUSE, 0));
    }
    ai.mMaterials[m] = am;
  }
}

// The mesh of group `g`, with material `g`.
aiMesh* make_mesh(const Scene& scene, const Group& group, std::size_t g) {
  auto* mesh = new aiMesh();
  mesh->mName.Set(scene_io::instance_node_name(scene, group.instance));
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
    if (group.texture >= 0)
      mesh->mTextureCoords[0][k] = aiVector3D(scene.uvs[globals[k]].x(), scene.uvs[globals[k]].y(), 0);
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
  return mesh;
}

// The meshes of all groups, and a node per instance holding its meshes (returned, in instance order).
std::vector<aiNode*> add_meshes(aiScene& ai, const Scene& scene, const std::vector<Group>& groups) {
  const std::size_t n = scene.instances.size();
  std::vector<aiMesh*> meshes;
  std::vector<aiNode*> instance_nodes(n, nullptr);
  std::vector<std::vector<unsigned>> node_meshes(n);
  for (std::size_t i = 0; i < n; ++i) instance_nodes[i] = new aiNode(scene_io::instance_node_name(scene, i));
  // A node without a mesh keeps an instance without triangles in the file.
  for (std::size_t g = 0; g < groups.size(); ++g) {
    aiMesh* mesh = make_mesh(scene, groups[g], g);
    node_meshes[groups[g].instance].push_back(static_cast<unsigned>(meshes.size()));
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
  return instance_nodes;
}

void attach(aiNode* parent, const std::vector<aiNode*>& children) {
  if (children.empty()) return;
  parent->mNumChildren = static_cast<unsigned>(children.size());
  parent->mChildren = new aiNode*[children.size()];
  for (std::size_t k = 0; k < children.size(); ++k) {
    parent->mChildren[k] = children[k];
    children[k]->mParent = parent;
  }
}

// Hierarchy: root -> rooms (in room order) -> their instances; instances without a room
// hang under the root after the rooms. Returns the nodes that go under the root.
std::vector<aiNode*> room_tree(const Scene& scene, const std::vector<aiNode*>& instance_nodes) {
  std::vector<aiNode*> room_nodes;
  std::vector<std::vector<aiNode*>> room_children(scene.rooms.size());
  std::vector<aiNode*> root_children;
  for (const auto& room : scene.rooms) room_nodes.push_back(new aiNode(scene_io::room_node_name(room)));
  for (std::size_t i = 0; i < instance_nodes.size(); ++i) {
    const int r = scene.instances[i].room;
    if (r >= 0 && static_cast<std::size_t>(r) < scene.rooms.size())
      room_children[static_cast<std::size_t>(r)].push_back(instance_nodes[i]);
    else
      root_children.push_back(instance_nodes[i]);
  }
  for (std::size_t r = 0; r < room_nodes.size(); ++r) attach(room_nodes[r], room_children[r]);
  std::vector<aiNode*> top = room_nodes;
  top.insert(top.end(), root_children.begin(), root_children.end());
  return top;
}

// The lights, as nodes without meshes after the rooms and instances.
void append_light_nodes(const Scene& scene, std::vector<aiNode*>& top) {
  for (const auto& light : scene.lights) top.push_back(new aiNode(scene_io::light_node_name(light)));
  if (!scene.lights.empty()) top.push_back(new aiNode("ambient:" + scene_io::format_float(scene.ambient)));
}

void write_glb(const aiScene& ai, const std::string& path) {
  Assimp::Exporter exporter;
  if (exporter.Export(&ai, "glb2", path) != AI_SUCCESS)
    throw Error(path + ": cannot write the GLB (assimp: " + exporter.GetErrorString() +
                "); check that the folder exists and is writable");
}

}  // namespace

void export_glb(const Scene& scene, const std::string& path) {
  SEGNAV_CHECK(scene.colors.size() == scene.positions.size() &&
                   scene.triangle_instance.size() == scene.triangles.size(),
               path + ": cannot export an inconsistent scene (" +
                   std::to_string(scene.positions.size()) + " vertices, " +
                   std::to_string(scene.colors.size()) + " colours, " +
                   std::to_string(scene.triangles.size()) + " triangles, " +
                   std::to_string(scene.triangle_instance.size()) + " triangle instance ids)");
  const auto tris = triangles_by_instance(scene, path);

  aiScene ai;  // owns and frees everything attached below
  ai.mRootNode = new aiNode(scene.name.empty() ? std::string("segnav_scene") : scene.name);
  add_textures(ai, scene, path);
  const std::vector<Group> groups = group_triangles(scene, tris);
  add_materials(ai, scene, groups);
  const std::vector<aiNode*> instance_nodes = add_meshes(ai, scene, groups);
  std::vector<aiNode*> top = room_tree(scene, instance_nodes);
  append_light_nodes(scene, top);
  attach(ai.mRootNode, top);
  write_glb(ai, path);
}

}  // namespace segnav::sim
