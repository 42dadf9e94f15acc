seamap_format: mission_info
format_version: 1
name: seq
source: kitti
input_path: /work/main/test_tmp/Kitti.Ok/seq
georeferenced: false
