# Objects from depth, without colour (open3d): the table a fitted plane, objects the pieces standing
# on it, each with its oriented bounding box; the palm still by its marker.  See plugins/perception/pointcloud.py.
name: pointcloud
params: {}
