name: home_7rooms
generator:
  style: home
  rooms: '7'
splits:
  test:
  - generate:
      seed: 7007
      count: 8
