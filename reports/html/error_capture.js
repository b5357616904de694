
window.__reportErrors = [];
(function () {
  function record(message) {
    window.__reportErrors.push(String(message));
    var el = document.getElementById('report-errors');
    if (el) { el.textContent = window.__reportErrors.join('\n'); el.hidden = false; }
    if (document.body) document.body.setAttribute('data-errors', String(window.__reportErrors.length));
  }
  window.addEventListener('error', function (e) { record('error: ' + e.message); });
  window.addEventListener('unhandledrejection', function (e) { record('rejection: ' + e.reason); });
  var original = console.error;
  console.error = function () {
    record('console.error: ' + Array.prototype.join.call(arguments, ' '));
    return original.apply(console, arguments);
  };
  window.__reportRecordError = record;
})();
