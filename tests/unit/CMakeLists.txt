add_subdirectory(sims)
add_subdirectory(models)
add_subdirectory(backend)
