add_subdirectory(sims)
add_subdirectory(models)
