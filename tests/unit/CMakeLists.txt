add_subdirectory(sims)
