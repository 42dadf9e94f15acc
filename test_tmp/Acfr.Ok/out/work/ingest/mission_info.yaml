seamap_format: mission_info
format_version: 1
name: acfr
source: acfr
input_path: /work/main/test_tmp/Acfr.Ok/acfr
georeferenced: true
origin:
  latitude_deg: 37.539999999999999
  longitude_deg: 137.9383
  height_m: 0
crs:
  utm_zone: 53
  hemisphere: N
  epsg: 32653
