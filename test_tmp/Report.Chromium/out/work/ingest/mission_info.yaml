seamap_format: mission_info
format_version: 1
name: seamap-sim-tiny-seed7
source: mission
input_path: /work/main/build/tests/test_data/tiny
georeferenced: true
origin:
  latitude_deg: -43.072299999999998
  longitude_deg: 147.94550000000001
  height_m: 0
crs:
  utm_zone: 55
  hemisphere: S
  epsg: 32755
