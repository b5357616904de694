
(function () {
  var data = JSON.parse(document.getElementById('report-data').textContent);
  var palette = ['#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2',
                 '#7f7f7f', '#bcbd22', '#17becf'];
  // Line styles of successive seeds.
  var dashes = [[], [6, 3], [2, 2], [8, 3, 2, 3], [12, 4]];
  var drawn = 0;
  Chart.defaults.animation = false;
  Chart.defaults.font.size = 11;
  function color(i) { return palette[i % palette.length]; }
  function box(parent, title) {
    var fig = document.createElement('div');
    fig.className = 'chart';
    var h = document.createElement('h4');
    h.textContent = title;
    fig.appendChild(h);
    var holder = document.createElement('div');
    holder.className = 'canvas-holder';
    var canvas = document.createElement('canvas');
    holder.appendChild(canvas);
    fig.appendChild(holder);
    parent.appendChild(fig);
    return canvas;
  }
  // Whiskers of +- std over seeds on the bars of dataset 0.
  var whiskers = {
    id: 'wsnerfWhiskers',
    afterDatasetsDraw: function (chart) {
      var ds = chart.data.datasets[0];
      if (!ds || !ds.wsnerfStd) return;
      var meta = chart.getDatasetMeta(0), y = chart.scales.y, ctx = chart.ctx;
      ctx.save();
      ctx.strokeStyle = '#222';
      ctx.lineWidth = 1.5;
      meta.data.forEach(function (bar, i) {
        var m = ds.data[i], s = ds.wsnerfStd[i];
        if (m === null || !s) return;
        var top = y.getPixelForValue(m + s), bottom = y.getPixelForValue(m - s);
        ctx.beginPath();
        ctx.moveTo(bar.x, top); ctx.lineTo(bar.x, bottom);
        ctx.moveTo(bar.x - 6, top); ctx.lineTo(bar.x + 6, top);
        ctx.moveTo(bar.x - 6, bottom); ctx.lineTo(bar.x + 6, bottom);
        ctx.stroke();
      });
      ctx.restore();
    }
  };
  function bars(parent, spec) {
    var points = [];
    spec.seeds.forEach(function (list, i) {
      list.forEach(function (p) { points.push({x: spec.methods[i], y: p.value, seed: p.seed}); });
    });
    var lo = Infinity, hi = -Infinity;
    spec.means.forEach(function (m, i) { lo = Math.min(lo, m - spec.stds[i]); hi = Math.max(hi, m + spec.stds[i]); });
    points.forEach(function (p) { lo = Math.min(lo, p.y); hi = Math.max(hi, p.y); });
    var pad = (hi - lo) * 0.15 || Math.abs(hi) * 0.05 || 1;
    new Chart(box(parent, spec.title), {
      type: 'bar',
      data: {
        labels: spec.methods,
        datasets: [
          {type: 'bar', label: 'mean over seeds (whisker: ± std)', data: spec.means, wsnerfStd: spec.stds,
           backgroundColor: spec.methods.map(function (_, i) { return color(i) + '99'; }),
           borderColor: spec.methods.map(function (_, i) { return color(i); }), borderWidth: 1},
          {type: 'scatter', label: 'each seed', data: points, backgroundColor: '#000', pointRadius: 3}
        ]
      },
      options: {
        responsive: true, maintainAspectRatio: false,
        scales: {x: {type: 'category'}, y: {min: lo - pad, max: hi + pad, title: {display: true, text: spec.metric}}},
        plugins: {legend: {position: 'bottom'}, tooltip: {callbacks: {label: function (c) {
          return c.datasetIndex === 1 ? 'seed ' + c.raw.seed + ': ' + c.raw.y.toFixed(4)
                                      : 'mean ' + c.raw.toFixed(4) + ' ± ' + spec.stds[c.dataIndex].toFixed(4);
        }}}}
      },
      plugins: [whiskers]
    });
    drawn++;
  }
  function lines(parent, spec) {
    var datasets = spec.series.map(function (s, i) {
      return {label: s.label, data: s.x.map(function (x, k) {
                var y = s.y[k];
                if (spec.log && y !== null && y <= 0) y = null;
                return {x: x, y: y};
              }),
              borderColor: color(s.color), backgroundColor: color(s.color), pointRadius: 0,
              borderWidth: 1.5, borderDash: dashes[s.dash % dashes.length], spanGaps: false};
    });
    new Chart(box(parent, spec.title), {
      type: 'line',
      data: {datasets: datasets},
      options: {
        responsive: true, maintainAspectRatio: false, parsing: true,
        scales: {x: {type: 'linear', title: {display: true, text: 'step'}},
                 y: {type: spec.log ? 'logarithmic' : 'linear', title: {display: true, text: spec.y_label || ''}}},
        plugins: {legend: {position: 'bottom'}}
      }
    });
    drawn++;
  }
  function section(id, specs, draw, empty) {
    var parent = document.getElementById(id);
    if (!parent) return;
    if (!specs.length) { var p = document.createElement('p'); p.textContent = empty; parent.appendChild(p); return; }
    specs.forEach(function (spec) {
      try { draw(parent, spec); } catch (e) { window.__reportRecordError('chart "' + spec.title + '": ' + e); }
    });
  }
  section('bars-charts', data.bars, bars, 'No metric values to plot.');
  section('curves-charts', data.curves, lines, 'No run has telemetry.');
  section('controller-charts', data.controller, lines, 'No run has controller telemetry (ctrl_* keys).');
  document.body.setAttribute('data-charts', String(drawn));
  document.body.setAttribute('data-errors', String(window.__reportErrors.length));
})();
