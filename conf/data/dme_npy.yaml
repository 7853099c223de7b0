# The real export of a public DME reproduction (../shared/data/robobarista-dme):
# 1225 demonstrations at 15 waypoints, 248 pairs; checksums from its README.
source: dme_npy
path: ${paths.shared}/data/robobarista-dme
file_sha256:
  traj_data_1225.npy: 091b9554f21fe7a0a8b5b01dcd0554ab8c35be041c382c77736b99987c592b0d
  l_data_1225.npy: 1a4b80ee9b4ef5295b0e76d6a3562a125577a2968ab2e89e9707f2f2fe50a199
  l_data_248.npy: 15507b9c1d40424414c8bb36bd2630f0f01f41383ef908143f8c908df6b572ad
  pc_data_248.npy: 893845a7610dc41fa5782189d5fa7bafc87d6b5d4379f712d5a43d3dcb67e5eb
