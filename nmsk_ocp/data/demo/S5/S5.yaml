name: S5
sex: M
age: 25.0
height: 1.85
mass: 74.0
