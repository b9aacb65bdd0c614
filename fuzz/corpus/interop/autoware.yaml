x_resolution: 20.0
y_resolution: 20.0
0_0.pcd: [0, 0]
