# The real export of a public DME reproduction (../shared/data/robobarista-dme):
# 1225 demonstrations at 15 waypoints, 248 pairs; checksums from its README.
#
# Where it comes from: GitHub cjerry1243/Deep_Multimodal_Embedding, folder Processed_data/,
# pinned at commit 5cb42497 (the commit that the code index records for all four files).
# Verified offline, from an index of the repository's files: the four paths and that commit;
# the files are stored as binary (the index holds no text for them, as it would for a Git LFS
# pointer), there is no .gitattributes, and they are 0.5-2.5 MB (the local copy), so they are
# plain git blobs and raw.githubusercontent.com serves them. Not verified (no internet here):
# a real fetch, and that the bytes at that commit have the sha256 below (taken from the local
# copy). A mismatch fails the download naming the file and URL; nothing is kept.
# If the files turn out to be LFS: dme_base_url=https://media.githubusercontent.com/media
source: dme_npy
# A local copy: used when this folder exists. null (or a folder that is not there): download.
path: ${paths.shared}/data/robobarista-dme
file_sha256:
  traj_data_1225.npy: 091b9554f21fe7a0a8b5b01dcd0554ab8c35be041c382c77736b99987c592b0d
  l_data_1225.npy: 1a4b80ee9b4ef5295b0e76d6a3562a125577a2968ab2e89e9707f2f2fe50a199
  l_data_248.npy: 15507b9c1d40424414c8bb36bd2630f0f01f41383ef908143f8c908df6b572ad
  pc_data_248.npy: 893845a7610dc41fa5782189d5fa7bafc87d6b5d4379f712d5a43d3dcb67e5eb
# The download: <dme_base_url>/<dme_repo>/<dme_commit>/<dme_dir>/<file>, each file sha256-checked.
dme_repo: cjerry1243/Deep_Multimodal_Embedding
dme_commit: 5cb42497eaf5027da10b053dbd9c2c6b1e452545
dme_dir: Processed_data
dme_base_url: https://raw.githubusercontent.com   # a mirror or a local server (tests) instead
