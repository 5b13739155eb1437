# The blob store (blobstore/): keys, atomic commits, reads, listing, removal, the quota, and a
# writer killed mid-blob (a child process) leaving nothing under the key.
patina_add_gtest(NAME blob_store_test
  SOURCES blob_store_test.cpp
  LIBS patina_blobstore
  LABELS unit blobstore
  TIMEOUT 60)
