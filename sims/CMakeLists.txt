# segnav_sim: scenes, loaders, the procedural generator, the renderer, navigation, tasks,
# environments and the segmentation data (dataset/).
# It depends on nothing of models/ or backend/.

# The category alias table is data; it is compiled in so a binary needs no data folder.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/category_aliases.json SEGNAV_CATEGORY_ALIASES_JSON)
configure_file(scene/category_aliases_data.h.in
               ${CMAKE_BINARY_DIR}/generated/sims/scene/category_aliases_data.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS data/category_aliases.json)

add_library(segnav_sim
  core/thread_pool.cpp
  core/marked_section.cpp
  core/atomic_file.cpp
  core/file_hash.cpp
  scene/categories.cpp
  scene/scene.cpp
  scene/subdivide.cpp
  scene/procgen.cpp
  scene/procgen_atypical.cpp
  scene/procgen_objects.cpp
  scene/procgen_layout.cpp
  scene/procgen_furnishing.cpp
  scene/procgen_designs.cpp
  scene/procgen_house.cpp
  scene/procgen_lights.cpp
  scene/procgen_textures.cpp
  scene/layout_statistics.cpp
  scene/scene_io.cpp
  scene/io/naming.cpp
  scene/io/sidecars.cpp
  scene/io/assimp_meshes.cpp
  scene/io/generic_reader.cpp
  scene/io/hm3d_reader.cpp
  scene/io/glb_export.cpp
  scene/scene_orientation.cpp
  render/camera.cpp
  render/ray_caster.cpp
  render/packet_shading.cpp
  render/lighting.cpp
  render/renderer.cpp
  render/flow.cpp
  render/image_io.cpp
  render/render_bench.cpp
  nav/nav_grid.cpp
  nav/geodesic.cpp
  nav/path_finder.cpp
  nav/follower.cpp
  nav/top_down_map.cpp
  task/metrics.cpp
  task/confusion_matrix.cpp
  task/intervals.cpp
  task/episode.cpp
  task/task_config.cpp
  env/scene_library.cpp
  env/environment.cpp
  env/sensors.cpp
  env/observations.cpp
  env/vector_env.cpp
  env/agents.cpp
  env/cue_explorer.cpp
  env/frontier_explorer.cpp
  env/evaluation.cpp
  env/co_detection.cpp
  env/sensor_noise.cpp
  dataset/shard_file.cpp
  dataset/segmentation_shards.cpp
  dataset/segmentation_generation.cpp
  dataset/colour_classifier.cpp
  dataset/trajectory_data.cpp
  dataset/downstream_data.cpp
  dataset/downstream_shards.cpp
)
target_include_directories(segnav_sim PUBLIC ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(segnav_sim
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads ${OpenCV_LIBS}
  PRIVATE embree assimp::assimp ZLIB::ZLIB)
# The generator must give the same scene for a seed on every CPU: no fused multiply-adds there.
set_source_files_properties(scene/procgen.cpp scene/procgen_objects.cpp scene/procgen_layout.cpp
                            scene/procgen_furnishing.cpp scene/procgen_atypical.cpp scene/procgen_designs.cpp
                            scene/procgen_house.cpp scene/procgen_lights.cpp scene/procgen_textures.cpp env/sensor_noise.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
