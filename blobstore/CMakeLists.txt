# patina_blobstore: the blob store interface every stored file goes through (uploads, staging,
# published versions, bake cache, hot-spot images) and its local-directory implementation.
add_library(patina_blobstore STATIC
  src/blob_store.cpp
)
target_include_directories(patina_blobstore PUBLIC include)
target_link_libraries(patina_blobstore PUBLIC patina_protocol)
patina_set_warnings(patina_blobstore)
