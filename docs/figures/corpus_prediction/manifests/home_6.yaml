name: home_6rooms
generator:
  style: home
  rooms: '6'
splits:
  test:
  - generate:
      seed: 7007
      count: 4
