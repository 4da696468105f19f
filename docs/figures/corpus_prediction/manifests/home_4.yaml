name: home_4rooms
generator:
  style: home
  rooms: '4'
splits:
  test:
  - generate:
      seed: 7007
      count: 4
