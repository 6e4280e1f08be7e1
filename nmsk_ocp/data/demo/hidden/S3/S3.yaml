name: S3
sex: M
age: 27.0
height: 1.75
mass: 76.0
